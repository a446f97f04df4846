add_subdirectory(util)
# Each module's unit tests live in tests/unit/<module>; integration tests start real processes.
file(GLOB MOCAP_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/unit/* ${CMAKE_CURRENT_SOURCE_DIR}/integration ${CMAKE_CURRENT_SOURCE_DIR}/e2e
  ${CMAKE_CURRENT_SOURCE_DIR}/bench)
foreach(dir ${MOCAP_TEST_DIRS})
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
