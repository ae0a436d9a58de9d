# server/: what the coordinator owns: the SQLite results store, and the farm
# (scheduler, single store writer, gRPC services, the coordinator binary).
add_library(mmrl_store STATIC
  store/results_reader.cc
  store/results_store.cc
  store/schema.cc
  store/tables.cc
  store/views.cc
  store/sqlite.cc
  store/wal_checkpointer.cc)
target_link_libraries(mmrl_store
  PUBLIC mmrl_core absl::status absl::statusor absl::function_ref
  PRIVATE mmrl_base SQLite::SQLite3 mmrl_flags)

# The planner (store/sweep_plan.h): a sweep's runs, their ids in a store and
# which are still to do; `mmrl run-sweep`, the coordinator and the benches.
add_library(mmrl_sweep_plan STATIC store/sweep_plan.cc)
target_link_libraries(mmrl_sweep_plan
  PUBLIC mmrl_store mmrl_runner mmrl_proto absl::status absl::statusor
  PRIVATE absl::strings mmrl_base mmrl_flags)

# What workers and coordinator share: the metrics codec and the token check.
add_library(mmrl_farm_common STATIC
  farm/auth.cc
  farm/channel.cc
  farm/codec.cc
  farm/malloc_tuning.cc)
target_link_libraries(mmrl_farm_common
  PUBLIC mmrl_core mmrl_farm_proto absl::status absl::statusor absl::strings
  PRIVATE mmrl_base mmrl_flags)

add_library(mmrl_coordinator STATIC
  farm/client_service.cc
  farm/coordinator.cc
  farm/scheduler.cc
  farm/store_writer.cc
  farm/worker_service.cc)
target_link_libraries(mmrl_coordinator
  PUBLIC mmrl_farm_common mmrl_store mmrl_proto mmrl_runner
  PRIVATE mmrl_base mmrl_claims mmrl_sweep_plan mmrl_flags)

add_executable(mmrl-coordinator farm/coordinator_main.cc)
target_link_libraries(mmrl-coordinator PRIVATE mmrl_coordinator mmrl_base mmrl_flags)
