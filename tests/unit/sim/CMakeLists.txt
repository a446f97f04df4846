mocap_add_test(NAME sim_tests
  SOURCES body_test.cc motion_test.cc camera_rig_test.cc scenario_test.cc blobs_test.cc
          mocap_sim_cli_test.cc mocap_sim_live_test.cc
  LIBS mocap_sim mocap_sim_opencv mocap_formats mocap_runtime)
# The CLI tests run the executable.
add_dependencies(sim_tests mocap-sim)
