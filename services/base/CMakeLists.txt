# Vocabulary every module shares and that knows nothing of the domain or the bus.
add_library(mocap_base INTERFACE)
target_include_directories(mocap_base INTERFACE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/proto)
