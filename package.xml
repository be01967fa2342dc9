<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hvi_ros</name>
  <version>0.1.0</version>
  <description>
    Hysteresis linearization of a piezoelectric hybrid vibration isolator:
    a Bouc-Wen model of the stack, its identification, a feedforward inverse
    compensator and a hybrid feedforward + PI controller, as ROS-free Python
    core code wrapped by rclpy nodes, with a simulated plant and sensor.
  </description>
  <maintainer email="hvi-ros@example.com">hvi_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- For launch/hvi_sim.launch.py. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- Optional: compiles the per-sample kernels; the code runs without it. -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!--
    Bag input and output use the pure-Python rosbags library, which has no
    rosdep key on every distribution: install it with `pip install rosbags`.
  -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
