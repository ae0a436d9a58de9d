# claims/: a sweep's claims decided from a results store (the stored spec's
# claims, the done runs' statistics, stats/'s confidence sequences and Holm).
add_library(mmrl_claims STATIC adaptive.cc evaluate.cc run_checks.cc)
target_link_libraries(mmrl_claims
  PUBLIC mmrl_proto mmrl_stats mmrl_store absl::status absl::statusor
  PRIVATE mmrl_base mmrl_checks mmrl_core mmrl_runner absl::strings mmrl_flags)
target_include_directories(mmrl_claims PUBLIC ${PROJECT_SOURCE_DIR})
