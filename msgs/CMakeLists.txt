cmake_minimum_required(VERSION 3.8)
project(fixture_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BalloonHand.msg"
  "msg/FixtureLayout.msg"
  "msg/StageRequest.msg"
  "msg/TrialMarker.msg"
  "msg/HandCommand.msg"
  "msg/HandState.msg"
  "msg/FixtureState.msg"
  "msg/FixtureFault.msg"
  "msg/StageStatus.msg"
  "msg/PayloadEstimate.msg"
  "srv/GetLayout.srv"
  "srv/Reposition.srv"
  "action/PlanLayout.action"
  "action/ApplyLayout.action"
  "action/Grip.action"
  "action/RunOperation.action"
  "action/RepairLayout.action"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
