<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the node's process: a shared-memory segment that holds whole frames.

  Fast DDS's default segment is 512 KB, so a 1920x1080 rgba8 frame (8.3 MB) goes out in fragments,
  and a subscriber on the same host that is still taking one frame loses the next ones' fragments
  (KEEP_LAST): with the default, a plain Python subscriber received 75-82 of 120 frames at 30 Hz,
  with this profile 111-120, and the node's own CPU a frame fell from 8.0 to 5.3 ms
  (benchmarks/publish_cost.py, docs/ROS.md "Large frames"). Only the publisher needs it.

  The node loads it by itself unless Fast DDS is configured otherwise or /dev/shm has less than twice
  the segment free (pixelsand_ros/ros/dds_profile.py; FASTRTPS_DEFAULT_PROFILES_FILE set empty keeps
  Fast DDS's defaults). UDPv4 stays on, for subscribers on other hosts.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>pixelsand_shm</transport_id>
      <type>SHM</type>
      <segment_size>67108864</segment_size>
      <maxMessageSize>33554432</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>pixelsand_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="pixelsand_frames" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>pixelsand_shm</transport_id>
        <transport_id>pixelsand_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
