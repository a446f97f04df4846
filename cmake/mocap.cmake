# Helpers shared by every module's CMakeLists.

# mocap_add_test(NAME <target> SOURCES <files...> LIBS <targets...>)
# A GoogleTest binary registered test by test with CTest. Tests run with the repo root as the
# working directory and MOCAP_DATA_DIR, MOCAP_BIN_DIR and MOCAP_SOURCE_DIR in the environment.
#
# The environment is not handed to gtest_discover_tests(PROPERTIES ENVIRONMENT ...): the
# discovery script flattens its property list, so "A=1;B=2" becomes the pair ENVIRONMENT A=1
# followed by a property named "B=2" (only the first variable reached the tests), and no escaping
# of the semicolons survives the trip through the custom command. Instead a small CTest include
# file, read after the discovered tests, sets the whole list on every test of the binary.
function(mocap_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} mocap_test_util GTest::gtest_main GTest::gmock Threads::Threads)
  set_target_properties(${T_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    TEST_LIST ${T_NAME}_TESTS
    PROPERTIES TIMEOUT 300)
  set(environment
      "MOCAP_DATA_DIR=${MOCAP_DATA_DIR}"
      "MOCAP_BIN_DIR=${CMAKE_BINARY_DIR}/bin"
      "MOCAP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  set(include_file "${CMAKE_CURRENT_BINARY_DIR}/${T_NAME}_environment.cmake")
  file(GENERATE OUTPUT "${include_file}" CONTENT
"foreach(test IN LISTS ${T_NAME}_TESTS)
  set_tests_properties(\"\${test}\" PROPERTIES ENVIRONMENT [==[${environment}]==])
endforeach()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${include_file}")
endfunction()

# mocap_add_benchmark(NAME <target> SOURCES <files...> LIBS <targets...>)
# A Google Benchmark binary in build/bin. Benchmarks measure; CI never gates on them.
function(mocap_add_benchmark)
  cmake_parse_arguments(B "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${B_NAME} ${B_SOURCES})
  target_link_libraries(${B_NAME} PRIVATE ${B_LIBS} benchmark::benchmark Threads::Threads)
endfunction()
