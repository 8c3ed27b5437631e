<?xml version="1.0" encoding="UTF-8"?>
<!-- hil/dds/loopback.xml: Cyclone DDS on loopback only (lo has no multicast in
     hil/vm): unicast discovery to localhost, automatic participant indices
     (each participant on the host gets its own unicast port), and enough
     indices for the vehicle, several consoles and the tests. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="localhost"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
