<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>beaconloc_bringup</name>
  <version>0.1.0</version>
  <description>Launch file and parameters to run beaconloc (BLE beacon localization) on a ROS 2 robot: the `beaconloc ros` node, scanning with BlueZ or subscribing location_tag, fusing /odom.</description>
  <maintainer email="beaconloc@example.org">beaconloc</maintainer>
  <license>MIT OR Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>beaconloc_msgs</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
