# File formats at the edges of the system: C3D (marker data interchange), TRC (OpenSim) and BVH
# (animation tools). Knows no bus.
add_library(mocap_formats STATIC
  c3d.cc
  c3d_parameters.cc
  c3d_reader.cc
  c3d_writer.cc
  trc.cc
  bvh.cc
  text_file.cc
)
target_link_libraries(mocap_formats PUBLIC mocap_base Eigen3::Eigen)

add_subdirectory(tools)
