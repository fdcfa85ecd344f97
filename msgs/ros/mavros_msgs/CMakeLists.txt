cmake_minimum_required(VERSION 3.8)
project(mavros_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Keep this list equal to msg/*.msg: a unit test of the hetpatrol-msgs crate checks it.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GlobalPositionTarget.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
