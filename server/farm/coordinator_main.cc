// mmrl-coordinator --listen 127.0.0.1:PORT --db FILE [--token-file FILE]
//     [--tls-cert FILE --tls-key FILE] [--lease-ms MS] [--max-attempts N]
//     [--max-leases-per-worker N] [--max-runs-per-sweep N] [--max-queued-runs N]
//     [--max-concurrent-submits N] [--max-json-depth N] [--max-db-bytes B] [--max-run-bytes B]
//     [--max-worker-bytes B]
// Prints "listening on HOST:PORT" on stdout once it serves; SIGTERM or SIGINT
// stops it cleanly. Exit codes: 0 stopped by a signal, 1 failure, 2 bad usage.
#include <signal.h>

#include <iostream>
#include <tuple>

#include "base/exit_codes.h"
#include "base/file.h"
#include "base/flags.h"
#include "runner/provenance.h"
#include "server/farm/auth.h"
#include "server/farm/coordinator.h"
#include "server/farm/malloc_tuning.h"

namespace {

const std::vector<mmrl::FlagSpec> kFlags = {
    {"listen", "HOST:PORT", "address to serve on (default 127.0.0.1:0; port 0 picks one)"},
    {"db", "FILE", "results database (created if missing)"},
    {"token-file", "FILE", "shared token (else $MMRL_TOKEN_FILE); required off loopback"},
    {"tls-cert", "FILE", "PEM certificate: serve TLS"},
    {"tls-key", "FILE", "PEM private key of --tls-cert"},
    {"lease-ms", "MS", "lease time of a run, 10..3600000 (default 10000)"},
    {"max-attempts", "N",
     "expired leases or failed commits before a run fails, 1..100 (default 3)"},
    {"max-db-bytes", "B",
     "size limit of the database, past which the coordinator is degraded as on a full disk "
     "(default 0: none)"},
    {"max-message-bytes", "B", "largest request accepted (default 67108864)"},
    {"max-leases-per-worker", "N",
     "leases one worker holds at once, at most (and at most 2 per registered thread), "
     "1..4096 (default 256)"},
    // Submission limits (issue 10 item 4); defaults and why: server/farm/coordinator.h.
    {"max-runs-per-sweep", "N", "runs one sweep may expand to, 1..1000000 (default 10000)"},
    {"max-queued-runs", "N",
     "pending + running runs over all sweeps before SubmitSweep is refused, 1..10000000 "
     "(default 25000)"},
    {"max-concurrent-submits", "N",
     "SubmitSweep calls expanding at once; more are refused at once, 1..64 (default 2)"},
    {"max-json-depth", "N",
     "deepest nesting of a submitted sweep's JSON, scanned before it is parsed, 8..100 "
     "(default 32; a sweep is 8 deep)"},
    // Buffer budgets (SchedulerOptions: why these defaults).
    {"max-run-bytes", "B",
     "metrics one lease may buffer, 1048576..17179869184 (default 25165824: 24 MiB)"},
    {"max-worker-bytes", "B",
     "metrics one worker's leases may buffer together, 1048576..68719476736 "
     "(default 536870912: 512 MiB)"},
};

int Usage(const std::string& message) {
  std::cerr << "mmrl-coordinator: " << message << "\ntry 'mmrl-coordinator --help'\n";
  return mmrl::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  mmrl::farm::TuneMallocForBulkBuffers();
  using mmrl::ParseInt;
  const std::vector<std::string> argv_vec(argv + 1, argv + argc);
  if (argv_vec.size() == 1 && argv_vec[0] == "--version") {
    std::cout << mmrl::runner::VersionText("mmrl-coordinator");
    return 0;
  }
  absl::StatusOr<mmrl::ParsedArgs> args = mmrl::ParseArgs(argv_vec, kFlags);
  if (!args.ok()) return Usage(std::string(args.status().message()));
  if (args->help) {
    std::cout << "usage: mmrl-coordinator --db FILE [--listen HOST:PORT] [options]\n\n"
                 "Serves the farm: owns the results database, leases runs to workers.\n\n"
                 "options:\n"
              << mmrl::FlagHelp(kFlags);
    return 0;
  }
  if (!args->positional.empty()) return Usage("unexpected argument '" + args->positional[0] + "'");
  if (!args->Get("db")) return Usage("--db is required");
  mmrl::farm::CoordinatorOptions options;
  options.db_path = *args->Get("db");
  if (args->Get("listen")) options.listen = *args->Get("listen");
  if (absl::Status s = mmrl::CheckHostPort("listen", options.listen); !s.ok()) {
    return Usage(std::string(s.message()));
  }
  absl::StatusOr<std::optional<std::string>> token =
      mmrl::farm::LoadToken(args->Get("token-file"), std::cerr);
  if (!token.ok()) return Usage(std::string(token.status().message()));
  if (*token) options.token = **token;
  if (args->Get("tls-cert").has_value() != args->Get("tls-key").has_value()) {
    return Usage("--tls-cert and --tls-key go together");
  }
  if (args->Get("tls-cert")) {
    options.tls_cert_file = *args->Get("tls-cert");
    options.tls_key_file = *args->Get("tls-key");
    // Checked here, before the database is opened (created), not at Start().
    for (const std::string& f : {options.tls_cert_file, options.tls_key_file}) {
      if (absl::StatusOr<std::string> pem = mmrl::ReadFile(f, "TLS file"); !pem.ok()) {
        return Usage(std::string(pem.status().message()));
      }
    }
  }
  if (args->Get("lease-ms")) {
    absl::StatusOr<long long> v = ParseInt("lease-ms", *args->Get("lease-ms"), 10, 3600000);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.scheduler.lease_ms = *v;
  }
  if (args->Get("max-attempts")) {
    absl::StatusOr<long long> v = ParseInt("max-attempts", *args->Get("max-attempts"), 1, 100);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.scheduler.max_attempts = static_cast<int>(*v);
  }
  if (args->Get("max-db-bytes")) {
    absl::StatusOr<long long> v =
        ParseInt("max-db-bytes", *args->Get("max-db-bytes"), 0, 1LL << 50);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_db_bytes = *v;
  }
  if (args->Get("max-message-bytes")) {
    absl::StatusOr<long long> v =
        ParseInt("max-message-bytes", *args->Get("max-message-bytes"), 1024, 1 << 30);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_message_bytes = static_cast<int>(*v);
  }
  if (args->Get("max-leases-per-worker")) {
    absl::StatusOr<long long> v =
        ParseInt("max-leases-per-worker", *args->Get("max-leases-per-worker"), 1, 4096);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.scheduler.max_leases_per_worker = static_cast<int>(*v);
  }
  if (args->Get("max-runs-per-sweep")) {
    absl::StatusOr<long long> v = ParseInt("max-runs-per-sweep", *args->Get("max-runs-per-sweep"),
                                           1, mmrl::runner::kMaxRunsPerSweep);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_runs_per_sweep = static_cast<size_t>(*v);
  }
  if (args->Get("max-queued-runs")) {
    absl::StatusOr<long long> v = ParseInt("max-queued-runs", *args->Get("max-queued-runs"), 1,
                                           mmrl::farm::kMaxQueuedRunsCap);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_queued_runs = static_cast<size_t>(*v);
  }
  if (args->Get("max-concurrent-submits")) {
    absl::StatusOr<long long> v =
        ParseInt("max-concurrent-submits", *args->Get("max-concurrent-submits"), 1,
                 mmrl::farm::kMaxConcurrentSubmitsCap);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_concurrent_submits = static_cast<int>(*v);
  }
  if (args->Get("max-json-depth")) {
    absl::StatusOr<long long> v =
        ParseInt("max-json-depth", *args->Get("max-json-depth"), mmrl::runner::kMinJsonDepth,
                 mmrl::runner::kMaxJsonDepthCap);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_json_depth = static_cast<int>(*v);
  }
  // Buffer budgets.
  for (const auto& [flag, field, max] :
       {std::tuple{"max-run-bytes", &options.scheduler.max_run_bytes, 1LL << 34},
        std::tuple{"max-worker-bytes", &options.scheduler.max_worker_bytes, 1LL << 36}}) {
    if (!args->Get(flag)) continue;
    absl::StatusOr<long long> v = ParseInt(flag, *args->Get(flag), 1LL << 20, max);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    *field = *v;
  }
  if (options.token.empty() && !mmrl::farm::IsLoopbackAddress(options.listen)) {
    return Usage("refusing to listen on a non-loopback address without a token");
  }
  mmrl::farm::WarnIfPlaintextToken(options.token, !options.tls_cert_file.empty(), options.listen,
                                   "mmrl-coordinator", std::cerr);

  // Signals are taken by sigwait below; block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  static const mmrl::farm::SteadyClock clock;
  const std::string listen = options.listen;
  absl::StatusOr<std::unique_ptr<mmrl::farm::Coordinator>> coordinator =
      mmrl::farm::Coordinator::Open(std::move(options), &clock);
  if (!coordinator.ok()) {
    std::cerr << "mmrl-coordinator: " << coordinator.status().message() << "\n";
    return mmrl::kExitFailure;
  }
  absl::StatusOr<int> port = (*coordinator)->Start();
  if (!port.ok()) {
    std::cerr << "mmrl-coordinator: " << port.status().message() << "\n";
    return mmrl::kExitFailure;
  }
  std::cout << "listening on " << listen.substr(0, listen.rfind(':')) << ":" << *port << std::endl;
  int sig = 0;
  sigwait(&signals, &sig);
  std::cerr << "mmrl-coordinator: signal " << sig << ", shutting down\n";
  (*coordinator)->Shutdown();
  return 0;
}
