# Stand-in for ros2/geometry2's tf2_msgs with only msg/TFMessage (what /tf and /tf_static
# carry). The definition is identical to upstream's, so the type hash matches and a distro
# tf2_msgs node interoperates. Built by the Makefile only when `import tf2_msgs` fails.
cmake_minimum_required(VERSION 3.21)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

include(${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/pip_wheel_fixup.cmake)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
