// Time and size of `mmrl report` over a large synthetic results database
// (bench/synthetic_store.h): by default 1 000 runs x 5 000 trials, the size the
// report must handle in under 5 s and 10 MB (issue 3). One item is one stored
// trial; the baseline, measured in the same run, is a bare SQLite scan of the
// trials table (ResultsReader::ScanTrials: rows and their steps summed), so the
// ratio says how close the report comes to the cost of reading the data once.
//
// usage: report_bench [--runs N] [--trials T] [--values V] [--pendulum P] [--dir DIR]
//                     [--keep] [--max-seconds S] [--max-mb M] [--max-scan-ratio R]
// --pendulum P adds P synthetic pendulum runs (upright_time, a21, traces) so that the
// report's Figures 4-8 sections have something to draw (the browser test).
// Exits 1 when the report takes longer than S seconds or is larger than M MB.
// With --max-scan-ratio R, a report slower than S seconds still passes when it
// takes less than R times the bare scan measured in the same run: on a machine
// shared with other jobs both slow down together, and CI should not fail for
// that (scripts/test.sh uses R = 10; unloaded, the report is ~5x the scan).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "bench/bench_clock.h"
#include "bench/synthetic_store.h"
#include "server/store/results_reader.h"

using mmrl::bench::Clock;
using mmrl::bench::Seconds;

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  mmrl::bench::SyntheticOptions options;
  options.runs = 1000;
  options.trials = 5000;
  options.param_values = 4;
  options.sweep_name = "bench";
  std::string dir = (fs::temp_directory_path() / "mmrl_report_bench").string();
  bool keep = false;
  double max_seconds = 5, max_mb = 10, max_scan_ratio = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "report_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--runs") {
      options.runs = std::atoi(next().c_str());
    } else if (a == "--trials") {
      options.trials = std::atoi(next().c_str());
    } else if (a == "--values") {
      options.param_values = std::atoi(next().c_str());
    } else if (a == "--pendulum") {
      options.pendulum_runs = std::atoi(next().c_str());
    } else if (a == "--dir") {
      dir = next();
    } else if (a == "--keep") {
      keep = true;
    } else if (a == "--max-seconds") {
      max_seconds = std::atof(next().c_str());
    } else if (a == "--max-scan-ratio") {
      max_scan_ratio = std::atof(next().c_str());
    } else if (a == "--max-mb") {
      max_mb = std::atof(next().c_str());
    } else {
      std::fprintf(stderr,
                   "usage: report_bench [--runs N] [--trials T] [--values V] [--pendulum P] "
                   "[--dir DIR] [--keep] [--max-seconds S] [--max-mb M] [--max-scan-ratio R]\n");
      return 2;
    }
  }
  if (options.runs < 1 || options.trials < 1) {
    std::fprintf(stderr, "report_bench: --runs and --trials must be >= 1\n");
    return 2;
  }
  fs::create_directories(dir);
  const std::string db = (fs::path(dir) / "bench.db").string();
  const std::string html = (fs::path(dir) / "bench_report.html").string();
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db + suffix);
  fs::remove(html);

  auto t0 = Clock::now();
  if (absl::Status s = mmrl::bench::WriteSyntheticStore(db, options); !s.ok()) {
    std::fprintf(stderr, "report_bench: %s\n", s.ToString().c_str());
    return 1;
  }
  const double write_s = Seconds(t0);
  const double trials = static_cast<double>(options.runs) * options.trials;
  std::printf("synthetic store: %d runs x %d trials (%.0f trials), %.1f MB, written in %.1f s\n",
              options.runs, options.trials, trials, fs::file_size(db) / 1e6, write_s);

  // Baseline: one bare scan of the trials table (warms the page cache for both).
  absl::StatusOr<std::unique_ptr<mmrl::store::ResultsReader>> reader =
      mmrl::store::ResultsReader::Open(db);
  if (!reader.ok()) {
    std::fprintf(stderr, "report_bench: %s\n", reader.status().ToString().c_str());
    return 1;
  }
  t0 = Clock::now();
  const absl::StatusOr<mmrl::store::ResultsReader::TrialScan> scan = (*reader)->ScanTrials();
  const double scan_s = Seconds(t0);
  if (!scan.ok()) {
    std::fprintf(stderr, "report_bench: %s\n", scan.status().ToString().c_str());
    return 1;
  }
  const long long rows = scan->rows;
  reader->reset();

  const std::string command =
      std::string(MMRL_BIN_DIR) + "/mmrl report --quiet --db '" + db + "' --out '" + html + "'";
  t0 = Clock::now();
  const int rc = std::system(command.c_str());
  const double report_s = Seconds(t0);
  if (rc != 0) {
    std::fprintf(stderr, "report_bench: '%s' failed (%d)\n", command.c_str(), rc);
    return 1;
  }
  const double mb = fs::file_size(html) / 1e6;
  std::printf("baseline: bare scan of %lld trial rows: %.2f s (%.1f M rows/s)\n", rows, scan_s,
              rows / scan_s / 1e6);
  std::printf("mmrl report: %.2f s (%.1f M trials/s, %.1fx the bare scan), %.2f MB -> %s\n",
              report_s, trials / report_s / 1e6, report_s / scan_s, mb, html.c_str());
  const bool fast = report_s < max_seconds;
  const bool fast_relative = max_scan_ratio > 0 && report_s < max_scan_ratio * scan_s;
  const bool ok = (fast || fast_relative) && mb < max_mb;
  std::printf("limits: < %.1f s and < %.1f MB: %s\n", max_seconds, max_mb,
              fast && mb < max_mb ? "met"
              : ok ? "time NOT MET in absolute terms, but within the allowed ratio to the bare "
                     "scan (a loaded machine)"
                   : "NOT MET");
  if (!keep) {
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(db + suffix);
  }
  return ok ? 0 : 1;
}
