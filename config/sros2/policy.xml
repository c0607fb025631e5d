<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access-control policy of the SAIP system (sros2's policy schema, version 0.2.0), for a
  system ROS 2 Jazzy whose Fast DDS has DDS-Security (the PyPI wheels' does not). One enclave
  per process kind; DDS grants per enclave, so a process holds exactly the rights below:

    /saip/lwr_sim          the simulator
    /saip/lwr_fri          the FRI bridge to a KRC (a real arm, or the simulator as KRC)
    /saip/saip_controller  the controller: the ONLY publisher of /torque_command (with
                           link:=fri_udp it also publishes joint_states and the link status)
    /saip/operator         the operator's tools: the ONLY publisher of setpoints, and the
                           parameter and simulator services' client
    /saip/monitor          read-only tools: the recorder, ros2 topic echo / hz

  Recipe: README, "A closed domain". Node-private names (~x) resolve under the profile's node;
  `*` matches any name part (DDS permissions are fnmatch patterns).
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/saip/lwr_sim">
      <profiles>
        <profile ns="/" node="lwr_sim">
          <topics publish="ALLOW">
            <topic>joint_states</topic>
            <topic>clock</topic>
            <topic>~link_status</topic>
            <topic>~krc/joint_states</topic>
            <topic>~krc/link_status</topic>
            <topic>~tool_pose</topic>
            <topic>~contact_wrench</topic>
            <topic>~phantom_wrench</topic>
            <topic>~contact_status</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>torque_command</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~reset</service>
            <service>~pause</service>
            <service>~step</service>
            <service>~set_phantom_pose</service>
            <service>~apply_push</service>
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/saip/lwr_fri">
      <profiles>
        <profile ns="/" node="lwr_fri">
          <topics publish="ALLOW">
            <topic>joint_states</topic>
            <topic>/lwr_sim/link_status</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>torque_command</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/saip/saip_controller">
      <profiles>
        <profile ns="/" node="saip_controller">
          <topics publish="ALLOW">
            <topic>torque_command</topic>
            <topic>joint_states</topic>
            <topic>/lwr_sim/link_status</topic>
            <topic>~state</topic>
            <topic>diagnostics</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>joint_states</topic>
            <topic>clock</topic>
            <topic>~target_pose</topic>
            <topic>~target_joints</topic>
            <topic>~target_path</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~reset_tanks</service>
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/saip/operator">
      <profiles>
        <profile ns="/" node="operator">
          <topics publish="ALLOW">
            <topic>/saip_controller/target_pose</topic>
            <topic>/saip_controller/target_joints</topic>
            <topic>/saip_controller/target_path</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>joint_states</topic>
            <topic>clock</topic>
            <topic>diagnostics</topic>
            <topic>/saip_controller/state</topic>
            <topic>/lwr_sim/link_status</topic>
            <topic>/lwr_sim/tool_pose</topic>
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <services request="ALLOW">
            <service>/saip_controller/describe_parameters</service>
            <service>/saip_controller/get_parameters</service>
            <service>/saip_controller/list_parameters</service>
            <service>/saip_controller/set_parameters</service>
            <service>/saip_controller/reset_tanks</service>
            <service>/lwr_sim/describe_parameters</service>
            <service>/lwr_sim/get_parameters</service>
            <service>/lwr_sim/list_parameters</service>
            <service>/lwr_sim/set_parameters</service>
            <service>/lwr_sim/reset</service>
            <service>/lwr_sim/pause</service>
            <service>/lwr_sim/step</service>
            <service>/lwr_sim/set_phantom_pose</service>
            <service>/lwr_sim/apply_push</service>
          </services>
          <services reply="ALLOW">
            <!-- every Jazzy node serves these; a tool's node name varies (_ros2cli_<pid>) -->
            <service>*/describe_parameters</service>
            <service>*/get_parameter_types</service>
            <service>*/get_parameters</service>
            <service>*/list_parameters</service>
            <service>*/set_parameters</service>
            <service>*/set_parameters_atomically</service>
            <service>*/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/saip/monitor">
      <profiles>
        <profile ns="/" node="monitor">
          <topics subscribe="ALLOW">
            <topic>joint_states</topic>
            <topic>torque_command</topic>
            <topic>clock</topic>
            <topic>diagnostics</topic>
            <topic>/saip_controller/state</topic>
            <topic>/lwr_sim/link_status</topic>
            <topic>/lwr_sim/tool_pose</topic>
            <topic>/lwr_sim/contact_wrench</topic>
            <topic>/lwr_sim/phantom_wrench</topic>
            <topic>/lwr_sim/contact_status</topic>
            <topic>/lwr_sim/krc/joint_states</topic>
            <topic>/lwr_sim/krc/link_status</topic>
            <topic>parameter_events</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>rosout</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <!-- every Jazzy node serves these; a tool's node name varies (_ros2cli_<pid>) -->
            <service>*/describe_parameters</service>
            <service>*/get_parameter_types</service>
            <service>*/get_parameters</service>
            <service>*/list_parameters</service>
            <service>*/set_parameters</service>
            <service>*/set_parameters_atomically</service>
            <service>*/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
