#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test; exits non-zero on any
# failure. `.ci/run` calls exactly this script.
#   1. Release build with warnings as errors: unit tests, then the experiment
#      tests (paper reproduction bands), then the farm's integration tests
#      (real coordinator and worker processes, faults injected), then a
#      formatting check.
#   2. AddressSanitizer + UBSan build: the unit tests again.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/deps.sh

echo "== Release build (-Werror) =="
scripts/build.sh build -DCMAKE_BUILD_TYPE=Release -DMMRL_WERROR=ON
echo "== unit tests =="
ctest --test-dir build -L unit --output-on-failure -j "$(nproc)"
echo "== experiment tests =="
ctest --test-dir build -L experiment --output-on-failure
echo "== farm integration tests =="
ctest --test-dir build -L integration --output-on-failure

echo "== formatting =="
git ls-files '*.cc' '*.h' | xargs clang-format --dry-run --Werror

echo "== ASan + UBSan build =="
scripts/build.sh build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMMRL_SANITIZE=ON -DMMRL_WERROR=ON \
  -DMMRL_BUILD_BENCH=OFF
echo "== unit tests under ASan + UBSan =="
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan -L unit --output-on-failure -j "$(nproc)"
echo "== all tests passed =="
