<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uuv_bringup</name>
  <version>0.1.0</version>
  <description>Composes the UUV fleet: the launcher, the recorder, the batch core, the offline bag analysis, figures, benchmarks and experiment tools.</description>
  <maintainer email="fleet@example.com">UUV fleet developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tornado</exec_depend>
  <exec_depend>python3-hypothesis</exec_depend>
  <exec_depend>uuv_msgs_py</exec_depend>
  <exec_depend>uuv_node_runtime</exec_depend>
  <exec_depend>uuv_ft_controller</exec_depend>
  <exec_depend>uuv_plant</exec_depend>
  <!-- exec_depend without a rosdep key (pip, requirements.txt): rosbags (bag reader and writer) -->
  <!-- exec_depend without a rosdep key (pip, requirements.txt): mcap (the recorder writes MCAP) -->
  <!-- exec_depend without a rosdep key (pip, requirements.txt): zstandard (comes with mcap; its error type) -->
  <!-- exec_depend without a rosdep key (pip, requirements.txt): backports.zstd (comes with rosbags on Python < 3.14; its error type) -->
  <!-- exec_depend without a rosdep key (pip, requirements.txt): dask (dask[distributed]: sweeps beyond one machine) -->
  <!-- exec_depend without a rosdep key (pip, requirements.txt): foxglove-sdk (the live view) -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- exec_depend without a rosdep key (pip, requirements.txt): mcap-ros2-support (an independent ROS 2 decoder of the bags; bench/bag_equal.py, the tests) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
