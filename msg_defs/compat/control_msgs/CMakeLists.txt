# Stand-in for ros-controls' control_msgs with only action/GripperCommand and the
# msg/GripperCommand it carries (what MoveIt's gripper controller clients send). The
# definitions are identical to upstream's, so the type hash matches and a distro client
# interoperates. Built by the Makefile only when `import control_msgs` fails.
cmake_minimum_required(VERSION 3.21)
project(control_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperCommand.msg"
  "action/GripperCommand.action"
  DEPENDENCIES action_msgs
)

include(${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/pip_wheel_fixup.cmake)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
