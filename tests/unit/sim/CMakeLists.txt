mocap_add_test(NAME sim_tests
  SOURCES body_test.cc motion_test.cc camera_rig_test.cc scenario_test.cc
  LIBS mocap_sim mocap_sim_opencv)
