# worker/: executes runs in parallel on TBB: the run pool (RunPool, the one
# TBB set-up), the in-process executor (ExecuteBatch, used by `mmrl run-sweep`)
# and the farm worker (RunFarmWorker, used by mmrl-worker and `mmrl local`).
add_library(mmrl_run_pool STATIC run_pool.cc)
target_link_libraries(mmrl_run_pool PRIVATE TBB::tbb mmrl_flags)

add_library(mmrl_worker STATIC executor.cc)
target_link_libraries(mmrl_worker
  PUBLIC mmrl_runner mmrl_proto absl::status absl::statusor
  PRIVATE mmrl_run_pool TBB::tbb mmrl_flags)

add_library(mmrl_farm_worker STATIC farm_worker.cc farm_worker_report.cc)
target_link_libraries(mmrl_farm_worker
  PUBLIC mmrl_farm_common mmrl_runner absl::status
  PRIVATE mmrl_run_pool mmrl_flags)

add_executable(mmrl-worker worker_main.cc)
target_link_libraries(mmrl-worker PRIVATE mmrl_farm_worker mmrl_base mmrl_flags)
