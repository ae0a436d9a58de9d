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
