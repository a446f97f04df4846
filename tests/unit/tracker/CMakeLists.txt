mocap_add_test(NAME tracker_core_test
  SOURCES tracker_core_test.cc test_skeleton.cc
  LIBS mocap_tracker mocap_tracker_cliquer)
mocap_add_test(NAME tracker_sim_test
  SOURCES tracker_sim_test.cc
  LIBS mocap_tracker mocap_sim)
mocap_add_test(NAME tracker_real_data_test
  SOURCES tracker_real_data_test.cc
  LIBS mocap_tracker mocap_formats mocap_calibrator)
mocap_add_test(NAME tracker_spread_test
  SOURCES tracker_spread_test.cc test_skeleton.cc
  LIBS mocap_tracker mocap_calibrator)
