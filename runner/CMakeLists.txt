# runner/: builds runs from their configuration (proto -> core), expands
# sweeps, executes a run in the calling thread.
add_library(mmrl_runner STATIC
  claim_spec.cc
  config_diff.cc
  config_fields.cc
  json_depth.cc
  execute.cc
  provenance.cc
  metrics_rules.cc
  recording.cc
  registry.cc
  sweep.cc
  sweep_growth.cc)
target_link_libraries(mmrl_runner
  PUBLIC mmrl_core mmrl_proto mmrl_stats absl::status absl::statusor absl::strings
  PRIVATE mmrl_base mmrl_flags)
# config_fields.cc embeds config.proto's comments (proto/CMakeLists.txt).
add_dependencies(mmrl_runner mmrl_config_docs)
