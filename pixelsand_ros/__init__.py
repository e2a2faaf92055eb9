"""pixelsand_ros: a pixel-particle sand simulation on off-screen OpenGL.

The simulation (:mod:`pixelsand_ros.simulation`) is plain Python; only
:mod:`pixelsand_ros.ros` imports rclpy.
"""

__version__ = "0.1.0"
