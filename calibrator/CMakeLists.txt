# Offline calibration: the skeleton from a free gym motion (paper section 4), later the camera
# rig. A pure core library (no bus) and the `mocap-calibrator` batch tool.
find_package(Ceres REQUIRED)

add_library(mocap_calibrator STATIC
  fragment_joining.cc
  fragment_tracking.cc
  frame_assignment.cc
  marker_labelling.cc
  swap_cutting.cc
  marker_clustering.cc
  bone_motion.cc
  joint_estimation.cc
  frame_noise_joint.cc
  skeleton_parameters.cc
  template_matching.cc
  skeleton_calibrator.cc
  track_pieces.cc
  local_joint_frames.cc
  one_axis_joints.cc
  marker_spread.cc
  marker_file_input.cc
  calibration_report.cc)
target_link_libraries(mocap_calibrator PUBLIC mocap_model mocap_formats mocap_base Eigen3::Eigen
  nlohmann_json::nlohmann_json
  PRIVATE Ceres::ceres)
target_include_directories(mocap_calibrator PUBLIC ${CMAKE_SOURCE_DIR})

# The live input (the `markers` topic) is the only part that needs the bus.
add_library(mocap_calibrator_live STATIC live_input.cc)
target_link_libraries(mocap_calibrator_live PUBLIC mocap_calibrator mocap_runtime)

add_executable(mocap-calibrator calibrator_main.cc)
target_link_libraries(mocap-calibrator PRIVATE mocap_calibrator mocap_calibrator_live CLI11::CLI11)
