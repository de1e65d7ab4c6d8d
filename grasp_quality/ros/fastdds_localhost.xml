<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the grasp_quality processes under
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (grasp_quality.ros.environment.configure_fastdds).

  One shared-memory transport with a 4 MiB segment. Fast DDS's own segment is 512 KiB: a
  message that does not fit it (a query of 10,000 grasps is 2.1 MB, its answer 1.4 MB) waits
  for the reliability protocol to repair what the segment could not take, about 10 ms each
  way on this package's benchmark host. rmw_fastrtps adds its own localhost UDP and
  shared-memory transports after this one under LOCALHOST, so discovery stays on the machine.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>grasp_quality_shm</transport_id>
      <type>SHM</type>
      <segment_size>4194304</segment_size>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="grasp_quality_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>grasp_quality_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
