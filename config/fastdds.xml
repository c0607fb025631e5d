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
The rest is the default: shared memory on this host (512 KiB segments; 4 MiB made the live
loop no better and, in 4 of 4 A/B pairs, its late cycles more), UDPv4 for discovery and
other hosts.

Each participant announces itself every second instead of Fast DDS' 3 s. A process that
starts beside running ones was otherwise often matched with them only at their next
announcement: of 18 starts measured, 7 took 1.4-2.9 s to get a first message, the others
0.18-0.91 s; with 1 s, 0.19-0.88 s in 12 of 12. Every `ros2` command, tool and test process
starts that way. 250 ms would match within 0.8 s, but costs every participant about 0.5 % of a
CPU more (measured: five idle participants), in events of roughly 250 µs (estimated: that CPU
over the announcements each receives) on its threads, the loop nodes' SCHED_FIFO ones
included; 1 s costs 0.07 % more.

Every process of a system should use the same profile: a port keeps the capacity of the
process that created it, also after that process was killed (`fastdds shm clean` removes
such leftovers; the harness runs it before each system it starts).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>saip_shm</transport_id>
      <type>SHM</type>
      <port_queue_capacity>8192</port_queue_capacity>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>saip_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="saip_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>saip_shm</transport_id>
        <transport_id>saip_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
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
</profiles>
