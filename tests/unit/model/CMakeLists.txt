mocap_add_test(NAME model_test
  SOURCES skeleton_test.cc kinematics_test.cc skeleton_io_test.cc double_exponential_smoothing_test.cc
  LIBS mocap_model)
