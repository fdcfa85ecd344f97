<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hetpatrol</name>
  <version>0.1.0</version>
  <description>
    Water-quality monitoring of a lake by a heterogeneous fleet of ASVs and drones, as ROS 2
    nodes in Rust: the world simulator (world_sim), one planner per ASV (asv), one camera per
    drone (drone_camera), the VAE-UNet importance estimator (estimator), the idleness and
    reward coordinator (coordinator), the fleet monitor (fleet_monitor) and the MCAP recorder
    (fleet_recorder). Built with cargo; scripts/install-ros lays the executables out where
    `ros2 run hetpatrol NODE` finds them.
  </description>
  <maintainer email="maintainers@example.invalid">hetpatrol maintainers</maintainer>
  <license>MIT</license>
  <license>Apache-2.0</license>

  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>hetpatrol_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
</package>
