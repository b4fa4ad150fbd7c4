<?xml version="1.0" encoding="UTF-8"?>
<!--
  Keep all DDS traffic on this machine: UDPv4 on 127.0.0.1 only, no builtin transports,
  127.0.0.1 as the only initial peer (README, "DDS stays on this machine"). grasp_nodes'
  launcher, CLI and tests set FASTDDS_DEFAULT_PROFILES_FILE to this file unless the user already
  points it elsewhere (do that on a real robot network).

  No shared-memory transport (session 15): Fast DDS's SHM ports live in /dev/shm with a named
  mutex each (sem.fastrtps_port<N>_mutex), and a process killed without its clean-up (SIGKILL:
  the launcher's last escalation, a crash, a test's kill) leaves them behind. Measured here
  after a day of test runs (214 dead participant segments, 100 port segments, 98 port
  mutexes): test/bag/test_bag_live.py failed 5 runs in a row, each on a fresh random domain,
  its publisher never matching the recorder (a pipe read then blocked until the run was
  stopped); with UDP on 127.0.0.1 only, the same files present, it passed, and with the files
  moved away SHM passed again. Stop 28's CI run (one failure at 53 %, then a test wedged until
  the 90-minute limit) fits the same mechanism (eProsima/Fast-DDS#1144: "shared-memory is
  corrupted and the next execution or already running processes can be affected"; workaround:
  disable SHM). Loopback UDP carries this graph's small messages at its rates.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>grasp_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="grasp_nodes_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>grasp_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!--
      A service's reply writer waits max_blocking_time for the calling client's reply reader to
      be matched before it gives up ("failed to send response (timeout): client will not
      receive response"; rmw_fastrtps reads this from the "service" publisher profile, default
      100 ms). A client's request can arrive before discovery has matched its reply reader; on
      a loaded 2-core machine that took longer than 100 ms and a /space_sweeper/save_map reply
      was lost (clean-clone CI, session 9). One second covers discovery under load; the wait
      only happens for a client that exists and is not yet matched, never for one that left.
    -->
    <!--
      Reliable writers repair a lost sample only after a HEARTBEAT, and a reliable reader
      delivers in order: every later sample waits behind the lost one. Fast DDS' default
      heartbeat period is 3 s; the lockstep graph re-sends a command for a re-announced tick
      within 0.5 s, but the copy waits behind the lost original (sim resumed 1.0 s late in 3 of
      22 runs of the stalled-simulator test, session 10). Heartbeats go out only while a writer
      has unacknowledged samples, so a short period costs nothing on an idle topic.
    -->
    <publisher profile_name="grasp_nodes_writers" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </publisher>

    <publisher profile_name="service">
      <qos>
        <reliability>
          <max_blocking_time>
            <sec>1</sec>
            <nanosec>0</nanosec>
          </max_blocking_time>
        </reliability>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </publisher>
  </profiles>
</dds>
