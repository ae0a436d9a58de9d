# bench/: throughput benchmarks. Each states what one item is and carries its
# baseline in the same run, so results are read as ratios.
add_executable(hunting_bench hunting_bench.cc)
target_link_libraries(hunting_bench PRIVATE mmrl_core benchmark::benchmark_main mmrl_flags)

add_executable(sweep_bench sweep_bench.cc)
target_link_libraries(sweep_bench PRIVATE mmrl_worker mmrl_runner mmrl_store mmrl_sweep_plan
  mmrl_flags)
target_compile_definitions(sweep_bench PRIVATE MMRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Synthetic results databases (also used by tests/dashboard), and the report benchmark.
# (tests/CMakeLists.txt defines the same target when it comes first.)
if(NOT TARGET mmrl_synthetic)
  add_library(mmrl_synthetic STATIC synthetic_store.cc)
  target_link_libraries(mmrl_synthetic PUBLIC mmrl_store mmrl_runner
    PRIVATE mmrl_base mmrl_sweep_plan mmrl_flags)
endif()
add_executable(report_bench report_bench.cc)
target_link_libraries(report_bench PRIVATE mmrl_synthetic mmrl_flags)
target_compile_definitions(report_bench PRIVATE MMRL_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
add_dependencies(report_bench mmrl)
add_executable(farm_bench farm_bench.cc)
target_link_libraries(farm_bench PRIVATE mmrl_coordinator mmrl_farm_worker mmrl_cli mmrl_sweep_plan
  mmrl_flags)
target_compile_definitions(farm_bench PRIVATE MMRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(pendulum_bench pendulum_bench.cc)
target_link_libraries(pendulum_bench PRIVATE mmrl_core benchmark::benchmark_main mmrl_flags)
# The coordinator's buffer budgets: what the paper's runs buffer, and issue 10
# item 2's snapshot flood as a raw gRPC client (bench/budget_probe.cc).
add_executable(budget_probe budget_probe.cc)
target_link_libraries(budget_probe PRIVATE mmrl_farm_common mmrl_runner mmrl_base mmrl_flags)
add_executable(optimum_bench optimum_bench.cc)
target_link_libraries(optimum_bench PRIVATE mmrl_core benchmark::benchmark_main mmrl_flags)
