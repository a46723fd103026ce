<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS on this machine only: the loopback interface, no multicast, peers found by
     unicast on 127.0.0.1 (participant indices 0-63). Point CYCLONEDDS_URI at this file (ROS 2
     with rmw_cyclonedds_cpp too) to see an encircle team that runs here. Cyclone still opens
     its receive sockets on 0.0.0.0: the tests run in their own network namespace. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
