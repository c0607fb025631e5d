<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saip_common</name>
  <version>0.1.0</version>
  <description>What both SAIP nodes share besides messages: one parameter schema per node,
    declared once as a frozen dataclass (validation without ROS, rclpy descriptors and
    set-callback, README tables), and the rclpy helpers of their 1 kHz loops (a subscription
    taken from its own wait set, a background executor, GC pacing), and a CDR codec of the
    per-cycle messages for raw take/publish.</description>
  <maintainer email="saip-dev@example.org">SAIP developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>builtin_interfaces</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>saip_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
