<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for camera images between processes on one host (pomona ros follow-rgbd).

  Fast DDS's default shared-memory segment (512 KB) is smaller than one 640 x 480 frame
  (0.9 MB colour + 1.2 MB depth): samples are fragmented, fragments are lost when the
  segment fills, best-effort frames are lost and reliable ones repaired seconds later
  (benchmarks/bench_ros_rgbd.py, BENCHMARKS.md). This profile gives every participant a
  32 MB segment and a 1024-message port queue, and keeps UDPv4 for discovery and other
  hosts. Export it for every process on the robot (the camera driver writes its images
  into its own segment):

      export FASTRTPS_DEFAULT_PROFILES_FILE=$(pomona ros fastdds-profile)
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>pomona_shm_large</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>
      <port_queue_capacity>1024</port_queue_capacity>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>pomona_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="pomona_large_images" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>pomona_shm_large</transport_id>
        <transport_id>pomona_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
