# server/: what the coordinator owns. For now the SQLite results store.
add_library(mmrl_store STATIC
  store/results_store.cc
  store/sqlite.cc)
target_link_libraries(mmrl_store
  PUBLIC mmrl_core absl::status absl::statusor
  PRIVATE SQLite::SQLite3 mmrl_flags)
