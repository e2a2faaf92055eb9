"""The ROS 2 layer: the ``pixelsand`` node (:mod:`.node`) and its parts. The only package that
imports rclpy; :mod:`.entry` is what ``pixelsand_node`` runs."""
