# The bus contract: generated C++ for every message in mocap/v1.
file(GLOB MOCAP_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mocap/v1/*.proto)
add_library(mocap_proto STATIC ${MOCAP_PROTOS})
target_link_libraries(mocap_proto PUBLIC protobuf::libprotobuf)
target_include_directories(mocap_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET mocap_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code is not ours to keep warning-free.
target_compile_options(mocap_proto PRIVATE -w)
