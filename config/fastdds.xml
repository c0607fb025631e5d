<?xml version="1.0" encoding="UTF-8" ?>
<!--
Fast DDS profile of this workspace's processes (env.sh and the launch files set
FASTRTPS_DEFAULT_PROFILES_FILE to it unless it is already set).

Why: Fast DDS' default shared-memory transport gives each participant a listening port of
512 messages. A reader that gets no CPU for a few hundred milliseconds (a recorder on a
loaded 2-core machine) overflows it at 1 kHz: the samples that do not fit are dropped,
best-effort ones (/clock) for good, reliable ones until the writer repairs them, up to a
second or more later, and a recorder stamps them there (docs/performance.md, "The recorder's
transport"). 8192 messages hold a stall of about two seconds of what the demo records in
real time (about 3 600 messages a second).
The shared-memory ports' health check times out after 90 ms instead of Fast DDS' 1 s. Fast
DDS (2.14) checks a port's listeners whenever a process first sends to it (a new reader, a
new participant). An idle listener proves itself alive only when its timed wait expires
(every third of the timeout), so the check can fail on a healthy idle port; the sender then
sleeps a third of the timeout in the sending thread, holding the transport's lock: for the
simulator, its cycle stood still for 333 ms (eProsima/Fast-DDS#6535, fixed upstream after
2.14; docs/performance.md, "A third of a second"). That came in 4 of 12 starts of the loop
with the default and in none of 12 with 90 ms (the longest cycle 2.7 ms), and two nodes
started together by hand reached command mode as soon (1.27-2.17 s, median 1.55, against
1.38-2.03 s, median 1.82). At 20 ms they came later (1.4-4.0 s): a node that is starting
(imports, mlockall) answered so short a check too late (docs/performance.md, "The health
check at 90 ms").
The rest is the default: shared memory on this host (512 KiB segments; 4 MiB made the live
loop no better and, in 4 of 4 A/B pairs, its late cycles more), and Fast DDS' built-in
transports beside it: UDPv4 for discovery and other hosts. With
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (env.sh's default) rmw_fastrtps replaces the built-in
ones by its own shared memory and a UDPv4 transport that reaches 32 participants on this host;
a UDPv4 transport of this profile's own came on top of that one, and every announcement went
out over both (64 datagrams instead of 32). A fresh participant sends its first announcement
before it listens, and the answers that come back meanwhile are lost: a process started beside
running ones then waits for their next periodic announcement (up to 1 s, below). With two UDPv4
transports that was about half of the starts, with one about one in five (docs/performance.md,
"Discovery: one UDP transport").

Participants announce themselves every second instead of Fast DDS' 3 s: a process started
beside running ones that lost their first answers (above) waits for their next announcement.
At 1 s with the 1 s health check, the simulator's state publish, under SCHED_FIFO, blocked
for 334 ms at its first announcement in most starts (that was the health check; reverted on
2026-12-20); with the 90 ms check, no start of 6 stalled, and the three modules of tests that
start most fresh processes took 102.5 and 90.6 s against 133.2 and 123.2 s with 3 s
(docs/performance.md, "Announcements every second again").

The setpoint topics' writers send a heartbeat every 50 ms instead of every 3 s (the profiles
named after the topics, which rmw_fastrtps looks up for each publisher). A reliable reader
acknowledges only in answer to a heartbeat, so a publisher that waits for its setpoint to be
acknowledged (the lockstep runner, before it resumes the paused simulator; the `ros2`
stand-in's `topic pub`) waited up to 3 s for each. The 1 kHz topics keep the default: a 20 s `make bench`
A/B with every writer at 50 ms was no better and perhaps worse (docs/performance.md).

Every process of a system should use the same profile: a port keeps the capacity (and the
health-check timeout) of the process that created it, also after that process was killed
(`fastdds shm clean` removes some such leftovers; the scenario runner and the tests also
remove every port file no live process maps, before each system they start).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>saip_shm</transport_id>
      <type>SHM</type>
      <port_queue_capacity>8192</port_queue_capacity>
      <healthy_check_timeout_ms>90</healthy_check_timeout_ms>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="saip_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>saip_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>true</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>1</sec>
            <nanosec>0</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="/saip_controller/target_pose">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/saip_controller/target_joints">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/saip_controller/target_path">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
