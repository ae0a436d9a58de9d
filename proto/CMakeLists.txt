# Generated C++ for the sweep schema and the run configuration, included as
# "mmrl/v1/<name>.pb.h". Generated code stays in the build tree (build/gen)
# and is compiled without the project's warning flags.
add_library(mmrl_proto STATIC
  mmrl/v1/config.proto
  mmrl/v1/sweep.proto)
set(mmrl_proto_out ${PROJECT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${mmrl_proto_out})
protobuf_generate(
  TARGET mmrl_proto
  LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${mmrl_proto_out})
target_include_directories(mmrl_proto PUBLIC ${mmrl_proto_out})
target_link_libraries(mmrl_proto PUBLIC protobuf::libprotobuf)

# The farm's services (farm.proto) with their gRPC stubs, in a library of
# their own so that only the farm's binaries link gRPC.
find_package(gRPC CONFIG REQUIRED)
add_library(mmrl_farm_proto STATIC mmrl/v1/farm.proto)
protobuf_generate(
  TARGET mmrl_farm_proto
  LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${mmrl_proto_out})
protobuf_generate(
  TARGET mmrl_farm_proto
  LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${mmrl_proto_out})
target_link_libraries(mmrl_farm_proto PUBLIC mmrl_proto gRPC::grpc++)

# config.proto's comments, for `mmrl keys` (runner/config_fields.h): its
# descriptor set with source info (the generated code drops the comments),
# embedded as bytes in mmrl/v1/config_docs.inc.
set(mmrl_config_desc ${mmrl_proto_out}/mmrl/v1/config.desc)
set(mmrl_config_docs ${mmrl_proto_out}/mmrl/v1/config_docs.inc)
add_custom_command(
  OUTPUT ${mmrl_config_docs}
  COMMAND protobuf::protoc --include_source_info --descriptor_set_out=${mmrl_config_desc}
          -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/mmrl/v1/config.proto
  COMMAND ${CMAKE_COMMAND} -DIN=${mmrl_config_desc} -DOUT=${mmrl_config_docs}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_bytes.cmake
  DEPENDS mmrl/v1/config.proto ${PROJECT_SOURCE_DIR}/cmake/embed_bytes.cmake
  COMMENT "Embedding config.proto's comments")
add_custom_target(mmrl_config_docs DEPENDS ${mmrl_config_docs})
