<?xml version="1.0" encoding="UTF-8" ?>
<!-- The cdsm processes' Fast DDS profile when discovery is limited to this machine
     (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST): one UDPv4 transport on the loopback interface
     and no shared memory, whose port health check can block a publish for 333 ms when a
     new reader appears (cdsm_ros/transport.py, docs/INTERFACES.md).  The nodes point
     FASTRTPS_DEFAULT_PROFILES_FILE here themselves; set it to your own file to override. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="cdsm_udp_loopback" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
