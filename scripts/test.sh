#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test; exits non-zero on any
# failure. `.ci/run` calls exactly this script.
#   1. Release build with warnings as errors: unit tests, then the experiment
#      tests (paper reproduction bands), then the farm's integration tests
#      (real coordinator and worker processes, faults injected; with them the
#      abuse suite, tests/abuse/abuse_suite.sh, labelled integration too).
#   2. The report (dashboard/): generated from a small fixture sweep whose name
#      is hostile markup and from a synthetic store with pendulum columns, each
#      loaded in headless Debian Chromium (tests/dashboard/browser_test.mjs:
#      every chart drawn, no console error, nothing injected); screenshots in
#      build/report-test/. Then the size test: 1000 runs x 5000 trials must give
#      a report in < 5 s and < 10 MB (bench/report_bench.cc). Then a formatting
#      check, and the include rules (scripts/check_includes.sh).
#   3. AddressSanitizer + UBSan build: the unit tests again.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/deps.sh chromium slurm-wlm munge openssl  # the report's browser test, the Slurm test, test certificates (TLS)
scripts/npm.sh

echo "== Release build (-Werror) =="
scripts/build.sh build -DCMAKE_BUILD_TYPE=Release -DMMRL_WERROR=ON
echo "== unit tests =="
ctest --test-dir build -L unit --output-on-failure -j "$(nproc)"
echo "== experiment tests =="
ctest --test-dir build -L experiment --output-on-failure
echo "== farm integration tests (and the abuse suite) =="
ctest --test-dir build -L integration --output-on-failure

echo "== report: browser test =="
rdir=build/report-test
rm -rf "$rdir"
mkdir -p "$rdir"
build/bin/mmrl run-sweep tests/dashboard/fixture_sweep.json --db "$rdir/fixture.db" --threads 2 --quiet
# Sweep names from run-sweep are restricted; other writers of the store are not.
hostile='</script><img src=x onerror=alert(1)>'
sqlite3 "$rdir/fixture.db" "UPDATE sweeps SET name = '$hostile';
  UPDATE runs SET run_key = run_key || '/<script>alert(2)</script>' WHERE agent = 'mmrl';"
build/bin/mmrl report --db "$rdir/fixture.db" --out "$rdir/fixture.html"
# 9 charts: the fixture's 7 of the figures and tables, and one per claim (its interval
# over seeds, under the renamed sweep: 2).
node tests/dashboard/browser_test.mjs "$rdir/fixture.html" "$rdir/fixture.png" --min-charts 9 \
  --expect-text "$hostile"
build/bin/report_bench --runs 30 --trials 1000 --values 3 --pendulum 12 --keep --dir "$rdir/synthetic"
# 17 charts: Fig. 2, Fig. 3 (2), Fig. 4 (2), Figs. 5 and 6 (prediction, reward and all seeds:
# 6), Fig. 7, Fig. 8 (3), robustness (one per experiment: 2).
node tests/dashboard/browser_test.mjs "$rdir/synthetic/bench_report.html" "$rdir/synthetic.png" \
  --min-charts 17
echo "== report: 1000 runs x 5000 trials in < 5 s and < 10 MB =="
# On a machine shared with other jobs, also accept < 10x a bare scan of the same table.
build/bin/report_bench --runs 1000 --trials 5000 --dir "$rdir/bench" --max-seconds 5 --max-mb 10 \
  --max-scan-ratio 10

echo "== formatting =="
git ls-files '*.cc' '*.h' | xargs clang-format --dry-run --Werror
echo "== include rules (ARCHITECTURE.md) =="
scripts/check_includes.sh

echo "== ASan + UBSan build (the unit-test binaries only, -O1) =="
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O1 \
  -DMMRL_SANITIZE=ON -DMMRL_WERROR=ON -DMMRL_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan -j "$(nproc)" --target core_tests farm_tests
echo "== unit tests under ASan + UBSan =="
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan -L unit --output-on-failure -j "$(nproc)"
echo "== all tests passed =="
