# The synthetic studio: actors, marker sets, motions, cameras, blobs and images with exact ground
# truth, and `mocap-sim` which writes scenarios or streams them live. It never links a solver
# (calibrator, tracker, reconstructor): the truth stays independent of what it judges.
#
# OpenCV is only needed by the tests (the projection is checked against cv::projectPoints).
# Debian's split packages ship the libraries without OpenCVConfig.cmake (that comes with the
# libopencv-dev metapackage), so fall back to finding the libraries directly.
find_package(OpenCV QUIET COMPONENTS core imgproc calib3d)
if(OpenCV_FOUND)
  add_library(mocap_sim_opencv INTERFACE)
  target_link_libraries(mocap_sim_opencv INTERFACE ${OpenCV_LIBS})
  target_include_directories(mocap_sim_opencv INTERFACE ${OpenCV_INCLUDE_DIRS})
else()
  find_path(MOCAP_OPENCV_INCLUDE opencv2/calib3d.hpp PATH_SUFFIXES opencv4 REQUIRED)
  find_library(MOCAP_OPENCV_CORE opencv_core REQUIRED)
  find_library(MOCAP_OPENCV_IMGPROC opencv_imgproc REQUIRED)
  find_library(MOCAP_OPENCV_CALIB3D opencv_calib3d REQUIRED)
  add_library(mocap_sim_opencv INTERFACE)
  target_include_directories(mocap_sim_opencv SYSTEM INTERFACE ${MOCAP_OPENCV_INCLUDE})
  target_link_libraries(mocap_sim_opencv INTERFACE
    ${MOCAP_OPENCV_CALIB3D} ${MOCAP_OPENCV_IMGPROC} ${MOCAP_OPENCV_CORE})
endif()

add_library(mocap_sim STATIC
  body.cc
  motion.cc
  camera_rig.cc
  occlusion.cc
  scenario.cc
  blobs.cc
  blob_file.cc
  ir_image.cc
  marker_frames.cc
  scenario_writer.cc)
target_link_libraries(mocap_sim PUBLIC mocap_model mocap_formats mocap_proto mocap_base Eigen3::Eigen)

# The bus is only needed by the executable's --live mode; the library knows no bus.
add_executable(mocap-sim tools/mocap_sim_main.cc)
target_link_libraries(mocap-sim PRIVATE mocap_sim mocap_runtime CLI11::CLI11)
