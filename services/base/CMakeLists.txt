# Vocabulary every module shares and that knows nothing of the domain or the bus: Status and
# Result<T>, and child processes.
add_library(mocap_base STATIC child_process.cc)
target_include_directories(mocap_base PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/proto)
