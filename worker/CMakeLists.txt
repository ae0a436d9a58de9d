# worker/: executes runs in parallel on TBB. Today the in-process executor;
# the gRPC worker binary builds on it.
add_library(mmrl_worker STATIC executor.cc)
target_link_libraries(mmrl_worker
  PUBLIC mmrl_runner mmrl_proto mmrl_store absl::status absl::statusor
  PRIVATE TBB::tbb mmrl_flags)
