<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sss_canonical_ros</name>
  <version>0.1.0</version>
  <description>
    Sidescan sonar pings to a canonical representation in real time: beam-pattern and
    Lambertian incidence-angle correction, and slant-range correction onto a fixed ground-range
    grid with the nadir removed. A live node, an offline bag/XTF replayer and evaluation tools
    around one numpy core.
  </description>
  <maintainer email="maintainers@sss-canonical.dev">sss_canonical_ros maintainers</maintainer>
  <license>MIT</license>

  <!-- The node and its messages (docs/spec.md section 3); the launch file. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- Optional, from pip (no rosdep key for most): rosbags, mcap, mcap-ros2-support, zstandard,
       pyxtf, opencv-python-headless, pillow, tqdm, matplotlib, rasterio, pyproj, dask,
       distributed; see README.md, "In a ROS 2 workspace". -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
