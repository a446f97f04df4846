# Shared by every test binary: where the real recordings and the built executables are, scratch
# directories, and child processes started for integration tests.
add_library(mocap_test_util STATIC test_paths.cc)
target_include_directories(mocap_test_util PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(mocap_test_util PUBLIC mocap_base GTest::gtest)
