# Test binaries mirror the source tree, a few binaries rather than many (link
# time on 2 cores). Labels: "unit" (fast, also run under ASan+UBSan) and
# "experiment" (paper reproduction checks, Release only).
include(GoogleTest)

# core_tests also holds stats/'s tests (tests/stats/: the anytime-valid
# statistics and their calibration by simulation, fixed seeds, >= 2000
# streams per method and case; core/util/rng.h draws the streams).
file(GLOB core_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/checks/*_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/stats/*_test.cc)
add_executable(core_tests ${core_test_sources})
target_link_libraries(core_tests PRIVATE mmrl_checks mmrl_core mmrl_stats GTest::gtest_main
  mmrl_flags)
# testing::TempDir() is this build's own folder (gtest reads TEST_TMPDIR): two
# builds of the tree (worktrees) testing at once never share a fixture's files.
set(mmrl_test_tmp ${PROJECT_BINARY_DIR}/test_tmp)
file(MAKE_DIRECTORY ${mmrl_test_tmp})
gtest_discover_tests(core_tests PROPERTIES LABELS unit
  ENVIRONMENT TEST_TMPDIR=${mmrl_test_tmp} DISCOVERY_TIMEOUT 60)

file(GLOB farm_test_sources CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/base/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/server/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/server/farm/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/runner/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/claims/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/worker/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/client/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/*_test.cc)
# Synthetic stores for the report tests (bench/CMakeLists.txt defines the same
# target when it comes first).
if(NOT TARGET mmrl_synthetic)
  add_library(mmrl_synthetic STATIC ${PROJECT_SOURCE_DIR}/bench/synthetic_store.cc)
  target_link_libraries(mmrl_synthetic PUBLIC mmrl_store mmrl_runner
    PRIVATE mmrl_base mmrl_sweep_plan mmrl_flags)
endif()
add_executable(farm_tests ${farm_test_sources})
# GCC 12 reports a false -Wmaybe-uninitialized inside <regex>'s std::function
# under -O1 with AddressSanitizer (GCC bug 105616); only this test uses <regex>.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/server/sql_ownership_test.cc
  PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
target_link_libraries(farm_tests PRIVATE mmrl_base mmrl_store mmrl_runner mmrl_claims mmrl_worker mmrl_cli
  mmrl_dashboard mmrl_synthetic mmrl_coordinator mmrl_farm_worker mmrl_run_pool mmrl_sweep_plan
  SQLite::SQLite3 GTest::gtest_main mmrl_flags)
target_compile_definitions(farm_tests PRIVATE
  MMRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MMRL_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
add_dependencies(farm_tests mmrl mmrl-coordinator mmrl-worker)
gtest_discover_tests(farm_tests PROPERTIES LABELS unit
  ENVIRONMENT TEST_TMPDIR=${mmrl_test_tmp} DISCOVERY_TIMEOUT 60)

file(GLOB experiment_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*_test.cc)
add_executable(experiment_tests ${experiment_test_sources})
target_link_libraries(experiment_tests PRIVATE mmrl_checks mmrl_worker mmrl_runner mmrl_core GTest::gtest_main
  mmrl_flags)
target_compile_definitions(experiment_tests PRIVATE MMRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(experiment_tests PROPERTIES LABELS experiment
  ENVIRONMENT TEST_TMPDIR=${mmrl_test_tmp} DISCOVERY_TIMEOUT 60)

# The farm with real processes on 127.0.0.1 (label "integration", Release
# only): worker and coordinator kills, a paused worker, malformed input,
# tokens, queries during ingestion. Needs the sqlite3 command-line shell.
add_test(NAME farm_integration
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/farm_integration.sh ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(farm_integration PROPERTIES LABELS integration TIMEOUT 900)

# deploy/slurm/mmrl-workers.sbatch on a single-node Slurm brought up for the
# test (root, slurm-wlm and munge; skipped without them).
# The version fence (issue 11 item 2) needs a worker of other numerics: the
# same mmrl-worker with one more translation unit that salts its fingerprint
# (a compile-time test option; one small TU and a link, not a second build of
# core and runner).
set(MMRL_TEST_FINGERPRINT_SALT "other-numerics" CACHE STRING
    "Salt of mmrl-worker-test-numerics' fingerprint (tests only)")
add_executable(mmrl-worker-test-numerics ${PROJECT_SOURCE_DIR}/worker/worker_main.cc
  integration/test_numerics_salt.cc)
target_compile_definitions(mmrl-worker-test-numerics PRIVATE
  MMRL_TEST_FINGERPRINT_SALT="${MMRL_TEST_FINGERPRINT_SALT}")
target_link_libraries(mmrl-worker-test-numerics PRIVATE mmrl_farm_worker mmrl_base mmrl_flags)
add_test(NAME version_fence
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/version_fence.sh ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(version_fence PROPERTIES LABELS integration TIMEOUT 300)

add_test(NAME slurm_integration
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/slurm_integration.sh ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(slurm_integration PROPERTIES LABELS integration TIMEOUT 600 SKIP_RETURN_CODE 77)

# The abuse suite of issue 10 (labels "abuse" and "integration").
add_subdirectory(abuse)

# Not a test: prints the seeds each typical claim needs to be decided.
add_executable(stats_seeds_to_decision ${CMAKE_CURRENT_SOURCE_DIR}/stats/seeds_to_decision.cc)
target_link_libraries(stats_seeds_to_decision PRIVATE mmrl_stats mmrl_flags)
