<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saip_parameters</name>
  <version>0.1.0</version>
  <description>One parameter schema per node, declared once as a frozen dataclass: validation
    (ROS-free), rclpy descriptors, declaration and set-callback, and README tables all come from
    it (the idea of generate_parameter_library, in plain Python).</description>
  <maintainer email="saip-dev@example.org">SAIP developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
