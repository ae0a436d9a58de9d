// abuse_client ATTACK --coordinator HOST:PORT [--token-file FILE] [options]
// A client of the farm of its own, for tests/abuse/abuse_suite.sh: it replays
// the reproductions of issue 10 against a real coordinator and checks the
// refusal codes (attacks.h lists the attacks). Prints "ok: ..." / "FAIL: ..."
// per expectation and "note: ..." for what it measured. Exit codes: 0 every
// expectation held, 1 one did not, 2 bad usage.
#include <signal.h>

#include <iostream>
#include <map>

#include "base/exit_codes.h"
#include "tests/abuse/attacks.h"

namespace mmrl::abuse {
namespace {

const std::vector<FlagSpec> kFlags = {
    {"coordinator", "HOST:PORT", "the coordinator's address"},
    {"token-file", "FILE", "the shared token"},
    {"leases", "FILE", "poison, snapshots: the lease file of a running `greedy`"},
    {"leases-out", "FILE", "greedy: where to write the leases it holds"},
    {"expect-cap-1", "N", "greedy: leases a worker of 1 thread must get (2)"},
    {"expect-cap-256", "N", "greedy: leases a worker of 256 threads must get (256)"},
    {"messages", "N", "poison (100), snapshots (24): messages to send"},
    {"max-run-id", "N", "poison: junk for run ids 1..N (64)"},
    {"lease-index", "I", "snapshots: which lease of the file (1)"},
    {"snapshots", "N", "snapshots: snapshots per message (3900)"},
    {"values", "N", "snapshots: values per snapshot (2000)"},
    {"concurrent", "N", "grid: concurrent submissions (4)"},
    {"depth", "N", "nested: nesting depth (20000)"},
    {"count", "N", "concurrent-submits: sweeps submitted at once (6)"},
    {"runs", "N", "concurrent-submits: runs per sweep (5000); million: runs (1000000)"},
    {"sweep-file", "FILE", "commit-fails, probes: the sweep to submit and lease from"},
    {"trials", "N", "commit-fails (17), probes (20): the trials of that sweep's runs"},
    {"rounds", "N", "commit-fails: leases to try at most (5)"},
    {"expect-attempts", "N", "commit-fails: the coordinator's --max-attempts (3)"},
    {"lease-wait-ms", "MS", "commit-fails: how long to wait for a re-lease (5000)"},
    {"spoil", "HOW", "commit-fails: dupkey (a snapshot twice) or none (the store fails)"},
    {"cause", "TEXT", "commit-fails: what the failure in GetStatus must say (constraint)"},
};

using Attack = int (*)(const Farm&, const ParsedArgs&);
const std::map<std::string, Attack> kAttacks = {
    {"greedy", Greedy},
    {"poison", Poison},
    {"snapshots", Snapshots},
    {"grid", Grid},
    {"million", Million},
    {"nested", Nested},
    {"concurrent-submits", ConcurrentSubmits},
    {"commit-fails", CommitFails},
    {"probes", Probes},
};

int Usage(const std::string& message) {
  std::cerr << "abuse_client: " << message << "\nattacks:";
  for (const auto& [name, f] : kAttacks) std::cerr << " " << name;
  std::cerr << "\noptions:\n" << FlagHelp(kFlags);
  return kExitUsage;
}

}  // namespace

long long IntFlag(const ParsedArgs& args, const std::string& name, long long fallback,
                  long long min, long long max) {
  if (!args.Get(name)) return fallback;
  absl::StatusOr<long long> v = ParseInt(name, *args.Get(name), min, max);
  if (!v.ok()) std::exit(Usage(std::string(v.status().message())));
  return *v;
}

std::string StringFlag(const ParsedArgs& args, const std::string& name, bool required) {
  if (!args.Get(name)) {
    if (required) std::exit(Usage("--" + name + " is required"));
    return "";
  }
  return *args.Get(name);
}

}  // namespace mmrl::abuse

int main(int argc, char** argv) {
  using namespace mmrl::abuse;
  // `greedy` waits for SIGTERM with sigtimedwait: block it before gRPC's
  // threads start, so that none of them takes the default action.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  const std::vector<std::string> argv_vec(argv + 1, argv + argc);
  absl::StatusOr<mmrl::ParsedArgs> args = mmrl::ParseArgs(argv_vec, kFlags);
  if (!args.ok()) return Usage(std::string(args.status().message()));
  if (args->positional.size() != 1) return Usage("give one attack");
  auto attack = kAttacks.find(args->positional[0]);
  if (attack == kAttacks.end()) return Usage("unknown attack '" + args->positional[0] + "'");
  absl::StatusOr<Farm> farm =
      Connect(StringFlag(*args, "coordinator", true), StringFlag(*args, "token-file", false));
  if (!farm.ok()) return Usage(std::string(farm.status().message()));
  return attack->second(*farm, *args);
}
