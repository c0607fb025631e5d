<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>saip_controller</name>
  <version>0.1.0</version>
  <description>Safety-Aware Intrinsically Passive (SAIP) Cartesian impedance controller for the
    KUKA LWR 4+ (Cardenas, MSc thesis, Twente 2017): a ROS-free math core on Pinocchio and a
    1 kHz rclpy node.</description>
  <maintainer email="saip-dev@example.org">SAIP developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>saip_msgs</exec_depend>
  <exec_depend>saip_common</exec_depend>
  <!-- The robot model: the one URDF, joint and frame names, drive armature. -->
  <exec_depend>lwr_description</exec_depend>
  <exec_depend>lwr_fri</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Compiles the step after Pinocchio (core/compiled_step.py). -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mujoco</test_depend>
  <!-- test_robot_model cross-checks RobotModel against the simulator's World. -->
  <test_depend>lwr_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
