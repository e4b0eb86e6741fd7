<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>climb_planner</name>
  <version>0.1.0</version>
  <description>
    Aircraft climb planner: the two-point boundary value problem of Botelho's flight mechanics
    example, solved by forward Euler, Newton's method and the paper's sweep, served as a ROS 2
    service with latched trajectory topics.
  </description>
  <maintainer email="dev@climb-planner.local">climb_planner developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <!-- the managed node, the client's get_state and launch/climb_planner.launch.py -->
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Compiles the kernels; without it they run as plain Python, a few hundred times slower
       (the node then warns at start and says so on /diagnostics). -->
  <exec_depend>python3-numba</exec_depend>
  <!-- launch/climb_planner.launch.py -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
