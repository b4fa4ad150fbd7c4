<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_nodes</name>
  <version>0.1.0</version>
  <description>Sensing and control for robust grasping with simple, compliant hands (Jentoft's
    thesis): piezo, tactile and joint-deflection contact detection, flexure joint-angle sensing,
    the space-sweeping mapper, grasping skills as services, a pybullet simulation of the hands
    and sensors, MCAP recording and replay, basin-of-attraction sweeps.</description>
  <maintainer email="dev@grasp-nodes.invalid">grasp_nodes developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>grasp_interfaces</exec_depend>
  <!-- tf2_msgs and control_msgs come from the distro; without one, the Makefile builds a
       stand-in with the same definitions from msg_defs/compat/ into the venv. -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-pybullet</exec_depend>
  <!-- mcap, mcap-ros2-support and rosbags have no rosdep keys: pip install them (README). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_copyright</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
