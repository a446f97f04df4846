# The skeleton model shared by calibrator, tracker and simulator: bones, joints, markers, forward
# kinematics, the humanoid template, skeleton files, prediction filters and the marker distance
# tables both the calibrator and the tracker use. Knows no bus.
add_library(mocap_model STATIC
  skeleton.cc kinematics.cc humanoid_template.cc skeleton_io.cc marker_distance_tables.cc)
target_link_libraries(mocap_model PUBLIC mocap_base mocap_proto Eigen3::Eigen)
