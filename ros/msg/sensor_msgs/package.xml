<?xml version="1.0"?>
<package format="2">
  <name>sensor_msgs</name>
  <version>1.0.0</version>
  <description>The sensor_msgs messages rinav-ros uses, as ROS 1 Noetic defines them.</description>
  <maintainer email="rinav@example.invalid">rinav</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
