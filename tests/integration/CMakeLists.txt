# Integration tests: real processes over a real bus. Each module keeps its entries in its own
# marked block below.

# ---- runtime (services/runtime) ----
add_executable(mocap-runtime-testservice runtime_testservice.cc)
target_link_libraries(mocap-runtime-testservice PRIVATE mocap_runtime CLI11::CLI11)
mocap_add_test(NAME runtime_integration_test
  SOURCES runtime_process_test.cc runtime_bus_tool_test.cc
  LIBS mocap_runtime nlohmann_json::nlohmann_json)
add_dependencies(runtime_integration_test mocap-runtime-testservice mocap-bus)
# ---- end runtime ----

# ---- tracker and C3D player (skeleton_tracker, services/formats/tools) ----
mocap_add_test(NAME tracker_integration_test
  SOURCES c3d_play_test.cc tracker_bvh_test.cc tracker_live_test.cc tracker_blender_test.cc
    test_environment_test.cc
  LIBS mocap_c3d_play mocap_formats mocap_model mocap_runtime nlohmann_json::nlohmann_json)
add_dependencies(tracker_integration_test mocap-c3d mocap-tracker mocap-sim)
# ---- end tracker ----

# ---- calibrator ----
mocap_add_test(NAME calibrator_integration_test SOURCES calibrator_live_test.cc
  LIBS mocap_model mocap_runtime)
add_dependencies(calibrator_integration_test mocap-calibrator mocap-sim)
# ---- end calibrator ----
