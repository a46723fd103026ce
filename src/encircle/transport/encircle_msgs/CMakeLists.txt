cmake_minimum_required(VERSION 3.8)
project(encircle_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GammaBroadcast.msg"
  "msg/PathUpdate.msg"
  "msg/ClosedPathUpdate.msg"
  "msg/VehicleSensors.msg"
  "msg/VehicleStep.msg"
  "msg/AgentReport.msg"
  "msg/CameraFrame.msg"
  "msg/PlanReport.msg"
  DEPENDENCIES std_msgs sensor_msgs
)

ament_package()
