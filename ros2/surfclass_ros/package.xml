<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>surfclass_ros</name>
  <version>0.1.0</version>
  <description>
    Live surface classification for wheeled robots from an IMU and the wheel joint states, with a surfclass
    bundle run by onnxruntime. The surfclass Python package (pip install "surfclass[runtime]") must be installed
    in the Python that runs ROS 2.
  </description>
  <maintainer email="surfclass@example.com">surfclass maintainers</maintainer>
  <license>MIT</license>

  <depend>rclpy</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>vision_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
