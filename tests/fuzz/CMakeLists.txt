# Fuzzing of the file formats. The entry functions (fuzz_entries.cc) are plain C++; their
# regression test runs in every build over the real recordings and mutated copies. The libFuzzer
# targets are built only with clang and -DMOCAP_FUZZ=ON, in a build of their own:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DMOCAP_FUZZ=ON
#   cmake --build build-fuzz --target c3d_fuzzer
#   build-fuzz/bin/c3d_fuzzer -max_total_time=300 build-fuzz/c3d-corpus $MOCAP_DATA_DIR
# A crashing input goes into corpus/<format>/ so the regression test keeps it.
add_library(mocap_fuzz_entries STATIC fuzz_entries.cc)
target_link_libraries(mocap_fuzz_entries PUBLIC mocap_formats)

mocap_add_test(NAME formats_fuzz_regression_test SOURCES fuzz_regression_test.cc LIBS mocap_fuzz_entries)

option(MOCAP_FUZZ "Build the libFuzzer targets (clang only)" OFF)
if(MOCAP_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  # The library is compiled again with coverage instrumentation for the fuzzer.
  get_target_property(formats_sources mocap_formats SOURCES)
  get_target_property(formats_dir mocap_formats SOURCE_DIR)
  list(TRANSFORM formats_sources PREPEND "${formats_dir}/")
  set(fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_library(mocap_formats_fuzz STATIC ${formats_sources} fuzz_entries.cc)
  target_link_libraries(mocap_formats_fuzz PUBLIC mocap_base Eigen3::Eigen)
  target_compile_options(mocap_formats_fuzz PRIVATE ${fuzz_flags})
  foreach(format c3d trc bvh)
    add_executable(${format}_fuzzer ${format}_fuzzer.cc)
    target_link_libraries(${format}_fuzzer PRIVATE mocap_formats_fuzz)
    target_compile_options(${format}_fuzzer PRIVATE ${fuzz_flags})
    target_link_options(${format}_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
