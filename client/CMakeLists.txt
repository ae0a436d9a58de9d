# client/: the `mmrl` command line (in-process commands, the farm's, the report).
add_library(mmrl_cli STATIC cli.cc farm_commands.cc farm_commands_util.cc farm_commands_query.cc
  farm_commands_local.cc report_command.cc claims_command.cc export_command.cc diff_command.cc
  keys_command.cc)
target_link_libraries(mmrl_cli
  PUBLIC mmrl_runner mmrl_worker mmrl_store mmrl_base
  PRIVATE mmrl_claims mmrl_dashboard mmrl_coordinator mmrl_farm_worker mmrl_sweep_plan SQLite::SQLite3
  mmrl_flags)
add_executable(mmrl main.cc)
target_link_libraries(mmrl PRIVATE mmrl_cli mmrl_flags)
