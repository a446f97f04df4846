# mocap-c3d: `info` reads a file; `play` publishes it on the bus (the only part of the formats
# module that knows the bus, kept out of mocap_formats).
add_library(mocap_c3d_play STATIC c3d_marker_frames.cc)
target_link_libraries(mocap_c3d_play PUBLIC mocap_formats mocap_proto)

add_executable(mocap-c3d mocap_c3d.cc)
target_link_libraries(mocap-c3d PRIVATE mocap_c3d_play mocap_runtime CLI11::CLI11
  nlohmann_json::nlohmann_json)
