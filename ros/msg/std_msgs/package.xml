<?xml version="1.0"?>
<package format="2">
  <name>std_msgs</name>
  <version>1.0.0</version>
  <description>The std_msgs messages rinav-ros uses, as ROS 1 Noetic defines them.</description>
  <maintainer email="rinav@example.invalid">rinav</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
