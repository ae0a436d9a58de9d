// mmrl-worker --coordinator HOST:PORT --threads N [--token-file FILE]
//     [--tls-ca FILE] [--max-leased N] [--name NAME] [--stop-grace-ms MS]
// Leases runs from a coordinator and runs them on N threads until SIGTERM or
// SIGINT, in any state (registering, leasing, running, reporting, coordinator
// gone): it leases nothing more, waits up to --stop-grace-ms for its running
// runs, reports what finished (one try per call past the grace, each within
// a 5 s deadline), leaves the rest to lease expiry and exits 0 (a coordinator
// that is alive but never answers can still hold it in a report). A second
// SIGTERM/SIGINT ends it at once with 128 + the signal's number.
// Exit codes: 0 stopped by a signal, 1 failure, 2 bad usage, 128+N a second signal N.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "base/exit_codes.h"
#include "base/flags.h"
#include "runner/provenance.h"
#include "server/farm/auth.h"
#include "server/farm/channel.h"
#include "server/farm/malloc_tuning.h"
#include "worker/farm_worker.h"

namespace {

const std::vector<mmrl::FlagSpec> kFlags = {
    {"coordinator", "HOST:PORT", "the coordinator's address"},
    {"threads", "N", "threads to run runs on, 1..256 (default: all cores)"},
    {"max-leased", "N", "runs held at once, 1..1024 (default: --threads)"},
    {"token-file", "FILE", "shared token (else $MMRL_TOKEN_FILE)"},
    {"tls-ca", "FILE", "PEM CA bundle: connect with TLS"},
    {"name", "NAME", "name shown by the coordinator (default host:pid)"},
    {"stop-grace-ms", "MS", "on SIGTERM, wait this long for running runs (default 1500)"},
};

int Usage(const std::string& message) {
  std::cerr << "mmrl-worker: " << message << "\ntry 'mmrl-worker --help'\n";
  return mmrl::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  mmrl::farm::TuneMallocForBulkBuffers();
  using mmrl::ParseInt;
  // Signals are taken by a sigwait thread; block them before any thread
  // (gRPC's included) starts, so that none of them gets the default action.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  const std::vector<std::string> argv_vec(argv + 1, argv + argc);
  if (argv_vec.size() == 1 && argv_vec[0] == "--version") {
    std::cout << mmrl::runner::VersionText("mmrl-worker");
    return 0;
  }
  absl::StatusOr<mmrl::ParsedArgs> args = mmrl::ParseArgs(argv_vec, kFlags);
  if (!args.ok()) return Usage(std::string(args.status().message()));
  if (args->help) {
    std::cout << "usage: mmrl-worker --coordinator HOST:PORT [--threads N] [options]\n\n"
                 "Runs leased runs until SIGTERM.\n\noptions:\n"
              << mmrl::FlagHelp(kFlags);
    return 0;
  }
  if (!args->positional.empty()) return Usage("unexpected argument '" + args->positional[0] + "'");
  if (!args->Get("coordinator")) return Usage("--coordinator is required");
  mmrl::worker::FarmWorkerOptions options;
  options.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (args->Get("threads")) {
    absl::StatusOr<long long> v = ParseInt("threads", *args->Get("threads"), 1, 256);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.threads = static_cast<int>(*v);
  }
  if (args->Get("max-leased")) {
    absl::StatusOr<long long> v = ParseInt("max-leased", *args->Get("max-leased"), 1, 1024);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.max_leased = static_cast<int>(*v);
  }
  if (args->Get("name")) options.name = *args->Get("name");
  options.stop_grace_ms = 1500;
  if (args->Get("stop-grace-ms")) {
    absl::StatusOr<long long> v =
        ParseInt("stop-grace-ms", *args->Get("stop-grace-ms"), 0, 24LL * 3600 * 1000);
    if (!v.ok()) return Usage(std::string(v.status().message()));
    options.stop_grace_ms = *v;
  }
  absl::StatusOr<std::optional<std::string>> token = mmrl::farm::LoadToken(args->Get("token-file"));
  if (!token.ok()) return Usage(std::string(token.status().message()));
  if (*token) options.token = **token;
  // As mmrl-coordinator and mmrl warn: a token sent without TLS off loopback.
  mmrl::farm::WarnIfPlaintextToken(options.token, args->Get("tls-ca").has_value(),
                                   *args->Get("coordinator"), "mmrl-worker", std::cerr);
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      mmrl::farm::MakeChannel(*args->Get("coordinator"), args->Get("tls-ca").value_or(""));
  if (!channel.ok()) return Usage(std::string(channel.status().message()));

  static std::atomic<bool> stop{false};
  // The first signal asks the worker to stop; a second one ends the process.
  // (sigwait runs on an ordinary thread: no async-signal-safety limits apply.)
  std::thread([signals] {
    int sig = 0;
    sigwait(&signals, &sig);
    stop.store(true);
    std::cerr << "mmrl-worker: stopping (signal " << sig << "); a second signal ends it at once\n";
    sigwait(&signals, &sig);
    _exit(128 + sig);
  }).detach();
  options.stop = &stop;

  mmrl::worker::FarmWorkerStats stats;
  const absl::Status status = mmrl::worker::RunFarmWorker(*channel, options, &stats);
  std::cerr << "mmrl-worker: " << stats.runs_completed << " run(s) committed, " << stats.runs_failed
            << " failed, " << stats.runs_rejected << " rejected, " << stats.runs_abandoned
            << " left to lease expiry\n";
  int rc = 0;
  if (!status.ok()) {
    std::cerr << "mmrl-worker: " << status << "\n";
    rc = absl::IsUnauthenticated(status) || absl::IsInvalidArgument(status) ? mmrl::kExitUsage
                                                                            : mmrl::kExitFailure;
  }
  // Abandoned runs still compute on the leaked pool's threads: end without
  // running static destructors under them.
  if (stats.runs_abandoned > 0) {
    std::cerr.flush();
    std::cout.flush();
    std::_Exit(rc);
  }
  return rc;
}
