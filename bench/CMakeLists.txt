# bench/: throughput benchmarks. Each states what one item is and carries its
# baseline in the same run, so results are read as ratios.
add_executable(hunting_bench hunting_bench.cc)
target_link_libraries(hunting_bench PRIVATE mmrl_core benchmark::benchmark_main mmrl_flags)

add_executable(sweep_bench sweep_bench.cc)
target_link_libraries(sweep_bench PRIVATE mmrl_worker mmrl_runner mmrl_store mmrl_flags)
target_compile_definitions(sweep_bench PRIVATE MMRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(pendulum_bench pendulum_bench.cc)
target_link_libraries(pendulum_bench PRIVATE mmrl_core benchmark::benchmark_main mmrl_flags)
