# Helpers shared by every module's CMakeLists.

# mocap_add_test(NAME <target> SOURCES <files...> LIBS <targets...>)
# A GoogleTest binary registered test by test with CTest. Tests run with the repo root as the
# working directory and MOCAP_DATA_DIR / MOCAP_BIN_DIR in the environment.
function(mocap_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} mocap_test_util GTest::gtest_main GTest::gmock Threads::Threads)
  set_target_properties(${T_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "MOCAP_DATA_DIR=${MOCAP_DATA_DIR};MOCAP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;MOCAP_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
               TIMEOUT 300)
endfunction()

# mocap_add_benchmark(NAME <target> SOURCES <files...> LIBS <targets...>)
# A Google Benchmark binary in build/bin. Benchmarks measure; CI never gates on them.
function(mocap_add_benchmark)
  cmake_parse_arguments(B "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${B_NAME} ${B_SOURCES})
  target_link_libraries(${B_NAME} PRIVATE ${B_LIBS} benchmark::benchmark Threads::Threads)
endfunction()
