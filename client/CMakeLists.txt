# client/: the `mmrl` command line.
add_library(mmrl_cli STATIC cli.cc args.cc)
target_link_libraries(mmrl_cli
  PUBLIC mmrl_runner mmrl_worker mmrl_store
  PRIVATE mmrl_flags)
add_executable(mmrl main.cc)
target_link_libraries(mmrl PRIVATE mmrl_cli mmrl_flags)
