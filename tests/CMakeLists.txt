add_subdirectory(util)
# The format fuzzers' regression test (and, with -DMOCAP_FUZZ=ON under clang, the fuzzers).
add_subdirectory(fuzz)
# Each module's unit tests live in tests/unit/<module> (found by globbing, so a new module's
# directory needs no entry here); integration tests start real processes, e2e tests run the
# demo, bench holds the benchmarks.
file(GLOB MOCAP_UNIT_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*)
foreach(dir ${MOCAP_UNIT_TEST_DIRS})
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
foreach(dir integration e2e bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
