# client/: the `mmrl` command line (in-process commands and the farm's).
add_library(mmrl_cli STATIC cli.cc args.cc farm_commands.cc)
target_link_libraries(mmrl_cli
  PUBLIC mmrl_runner mmrl_worker mmrl_store
  PRIVATE mmrl_coordinator mmrl_farm_worker SQLite::SQLite3 mmrl_flags)
add_executable(mmrl main.cc)
target_link_libraries(mmrl PRIVATE mmrl_cli mmrl_flags)
