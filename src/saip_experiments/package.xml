<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saip_experiments</name>
  <version>0.1.0</version>
  <description>The experiment framework of the SAIP workspace: scenario files run through the
    real nodes (lwr_sim, saip_controller, the recorder) in real time or lockstep, or offline
    through the same per-cycle classes; bag analysis, plots and pictures; `ros2 run
    saip_experiments demo` (the main job) and `ros2 run saip_experiments experiments` (the
    thesis' chapter 6).</description>
  <maintainer email="saip-dev@example.org">SAIP developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>lwr_description</exec_depend>
  <exec_depend>lwr_fri</exec_depend>
  <exec_depend>lwr_sim</exec_depend>
  <exec_depend>saip_bringup</exec_depend>
  <exec_depend>saip_common</exec_depend>
  <exec_depend>saip_controller</exec_depend>
  <exec_depend>saip_msgs</exec_depend>
  <exec_depend>saip_tools</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- mcap (pip) reads the bags, rosbags (pip) decodes them -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
