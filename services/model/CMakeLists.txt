# The skeleton model shared by calibrator, tracker and simulator: bones, joints, markers, forward
# kinematics, the humanoid template, skeleton files and prediction filters. Knows no bus.
add_library(mocap_model STATIC
  skeleton.cc kinematics.cc humanoid_template.cc skeleton_io.cc)
target_link_libraries(mocap_model PUBLIC mocap_base mocap_proto Eigen3::Eigen)
