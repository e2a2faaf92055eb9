<!-- Start the pixelsand node (the XML twin of pixelsand.launch.py):
     ros2 launch pixelsand_ros pixelsand.launch.xml [scene:=fireworks] [namespace:=robot1] [name:=sand]
                                                    [params_file:=/path/to/params.yaml] [show:=/path/to/show.yaml] -->
<launch>
  <arg name="scene" default="default" description="built-in scene name or a scene .yaml path"/>
  <arg name="namespace" default="" description="namespace of the node"/>
  <arg name="name" default="pixelsand" description="name of the node"/>
  <arg name="params_file" default="" description="a ROS 2 parameters file (empty: none)"/>
  <arg name="show" default="" description="a show file played against the node once it is up (empty: none)"/>
  <node pkg="pixelsand_ros" exec="pixelsand_node" name="$(var name)" namespace="$(var namespace)" output="screen"
        unless="$(eval '\'$(var params_file)\' != \'\'')">
    <param name="scene" value="$(var scene)"/>
  </node>
  <node pkg="pixelsand_ros" exec="pixelsand_node" name="$(var name)" namespace="$(var namespace)" output="screen"
        if="$(eval '\'$(var params_file)\' != \'\'')">
    <param from="$(var params_file)"/>
    <param name="scene" value="$(var scene)"/>
  </node>
  <node pkg="pixelsand_ros" exec="pixelsand" output="screen"
        args="show $(var show) --node $(var namespace)/$(var name)" if="$(eval '\'$(var show)\' != \'\'')"/>
</launch>
