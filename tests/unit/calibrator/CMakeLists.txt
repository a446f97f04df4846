add_library(mocap_calibrator_test_data STATIC synthetic_gym.cc)
target_link_libraries(mocap_calibrator_test_data PUBLIC mocap_calibrator mocap_model mocap_sim)
target_include_directories(mocap_calibrator_test_data PUBLIC ${CMAKE_SOURCE_DIR})

mocap_add_test(NAME calibrator_test SOURCES calibrator_test.cc
  LIBS mocap_calibrator mocap_calibrator_test_data)

mocap_add_test(NAME calibrator_labelling_sim_test SOURCES labelling_sim_test.cc
  LIBS mocap_calibrator mocap_sim)

mocap_add_test(NAME calibrator_real_data_test SOURCES calibrator_real_data_test.cc
  real_recordings.cc LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_plugin_gait_real_data_test SOURCES plugin_gait_real_data_test.cc
  real_recordings.cc LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_labelling_real_data_test SOURCES labelling_real_data_test.cc
  LIBS mocap_calibrator mocap_formats)

mocap_add_test(NAME calibrator_demo_take_test SOURCES calibrator_demo_take_test.cc
  LIBS mocap_calibrator mocap_demo mocap_sim)

mocap_add_test(NAME calibrator_template_test SOURCES template_matching_test.cc
  LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_one_axis_joints_test SOURCES one_axis_joints_test.cc
  LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_joint_bound_test SOURCES joint_bound_test.cc
  LIBS mocap_calibrator mocap_calibrator_test_data)

mocap_add_test(NAME calibrator_marker_clustering_test SOURCES marker_clustering_test.cc
  LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_unattached_bones_test SOURCES unattached_bones_test.cc
  LIBS mocap_calibrator mocap_calibrator_test_data)

mocap_add_test(NAME calibrator_hinge_placement_test SOURCES hinge_placement_test.cc
  LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_frame_noise_joint_test SOURCES frame_noise_joint_test.cc
  LIBS mocap_calibrator)

mocap_add_test(NAME calibrator_marker_file_input_test SOURCES marker_file_input_test.cc
  LIBS mocap_calibrator mocap_formats)
