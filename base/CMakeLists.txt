# base/: the ground floor every other folder but core/ may use: the flag
# parser, the exit codes, the status macros, reading a file. Abseil and the
# standard library only.
add_library(mmrl_base STATIC file.cc flags.cc)
target_link_libraries(mmrl_base PUBLIC absl::status absl::statusor PRIVATE absl::strings mmrl_flags)
target_include_directories(mmrl_base PUBLIC ${PROJECT_SOURCE_DIR})
