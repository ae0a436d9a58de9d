# base/: the ground floor every other folder but core/ may use: the flag
# parser, the exit codes, the status macros, reading a file, the build's
# provenance. Abseil and the standard library only.

# The provenance header, regenerated (if its text changed) on every build: a
# commit or an edit is picked up without re-running cmake (cmake/build_info.cmake).
set(mmrl_build_info_dir ${PROJECT_BINARY_DIR}/gen_build_info)
add_custom_target(mmrl_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${mmrl_build_info_dir}/base/build_info_gen.h
          -DBUILD_INFO_CONFIG=${PROJECT_BINARY_DIR}/build_info_config.cmake
          -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${mmrl_build_info_dir}/base/build_info_gen.h
  COMMENT "Reading the git state for the build's provenance"
  VERBATIM)

add_library(mmrl_base STATIC file.cc flags.cc build_info.cc)
add_dependencies(mmrl_base mmrl_build_info)
target_link_libraries(mmrl_base PUBLIC absl::status absl::statusor PRIVATE absl::strings mmrl_flags)
target_include_directories(mmrl_base PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${mmrl_build_info_dir})
