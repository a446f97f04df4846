add_executable(mocap-c3d mocap_c3d.cc)
target_link_libraries(mocap-c3d PRIVATE mocap_formats CLI11::CLI11 nlohmann_json::nlohmann_json)
