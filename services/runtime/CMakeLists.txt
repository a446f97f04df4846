# The service runtime: the bus (typed publisher/subscriber over ZeroMQ), the control socket, the
# service lifecycle (flags, config file, signals, heartbeat), logging, clocks, and the real-time
# loop of live sources (frame pacer, live playback).
find_package(yaml-cpp REQUIRED)

add_library(mocap_runtime STATIC
  bus.cc
  clock.cc
  config.cc
  context.cc
  control.cc
  endpoint.cc
  frame_pacer.cc
  live_playback.cc
  log.cc
  service.cc
  topic_types.cc)
target_link_libraries(mocap_runtime
  PUBLIC mocap_proto mocap_base PkgConfig::ZMQ Threads::Threads
  PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp)

add_executable(mocap-bus mocap_bus_main.cc)
target_link_libraries(mocap-bus PRIVATE mocap_runtime CLI11::CLI11)
