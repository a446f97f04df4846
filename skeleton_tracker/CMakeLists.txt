# Real-time skeleton tracking (paper section 5), several actors at once. `mocap_tracker` is the
# pure core (no bus, no files); `mocap-tracker` is the service shell and the batch tool.
find_library(CLIQUER_LIBRARY NAMES cliquer REQUIRED)
find_path(CLIQUER_INCLUDE_DIR cliquer/cliquer.h REQUIRED)

add_library(mocap_tracker STATIC
  actor_model.cc
  classification_graph.cc
  frame_cloud.cc
  max_clique.cc
  posture_fit.cc
  rigid_alignment.cc
  rigid_clique_search.cc
  sdls_ik.cc
  skeleton_tracker.cc
  reacquisition.cc
  hidden_chain.cc
  tracker_options.cc)
target_link_libraries(mocap_tracker PUBLIC mocap_model mocap_base Eigen3::Eigen)
target_include_directories(mocap_tracker PUBLIC ${CMAKE_SOURCE_DIR})

# libcliquer, for comparison with our solver (benchmark, tests); the tracker does not use it.
add_library(mocap_tracker_cliquer STATIC cliquer_max_clique.cc cliquer_shim.c)
target_include_directories(mocap_tracker_cliquer PRIVATE ${CLIQUER_INCLUDE_DIR} ${CMAKE_SOURCE_DIR})
# The C shim may keep cliquer's own style.
set_source_files_properties(cliquer_shim.c PROPERTIES COMPILE_OPTIONS "-Wno-pedantic;-Wno-sign-compare")
target_link_libraries(mocap_tracker_cliquer PUBLIC mocap_tracker ${CLIQUER_LIBRARY})

# Batch mode over files (C3D in; CSV, C3D out).
add_library(mocap_tracker_batch STATIC tracker_batch.cc)
target_link_libraries(mocap_tracker_batch PUBLIC mocap_tracker mocap_formats)

# The bus form of a pose, and the live service shell.
add_library(mocap_tracker_service STATIC pose_message.cc tracker_service.cc)
target_link_libraries(mocap_tracker_service PUBLIC mocap_tracker mocap_runtime mocap_proto
  PRIVATE CLI11::CLI11)

add_executable(mocap-tracker tracker_main.cc)
target_link_libraries(mocap-tracker PRIVATE mocap_tracker_batch mocap_tracker_service CLI11::CLI11)
