<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saip_tools</name>
  <version>0.1.0</version>
  <description>Tools a user of the SAIP workspace runs with ros2 run: record (a rosbag2 recorder
    of raw serialized messages, mcap or sqlite3, the embedded environment's ros2 bag record) and
    lossy_relay (forwards joint_states and torque_command, dropping a share of each),
    send_pose and send_joints (one setpoint from the command line, confirmed).</description>
  <maintainer email="saip-dev@example.org">SAIP developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>lwr_description</exec_depend>
  <exec_depend>saip_common</exec_depend>
  <exec_depend>saip_msgs</exec_depend>
  <!-- rosbags (pip) writes the bags -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
