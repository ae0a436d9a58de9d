// The attacks of issue 10 ("Bounded under abuse"), one function per
// abuse_client subcommand. Each connects as a client of its own (raw stubs,
// tests/abuse/abuse_rpc.h), sends what the reproduction sent, checks
// the coordinator's answers against the expected refusal codes and returns
// the process exit code: 0 when every expectation held, 1 otherwise, 2 for bad
// usage. Memory and the honest worker are checked by the driver
// (tests/abuse/abuse_suite.sh), which reads /proc.
//
//   greedy              item 3: lease caps (threads 1 and 256 against 1024); holds the
//                       leases by heartbeat until SIGTERM, in a file for the others
//   poison              item 1: junk metric names for unleased and foreign runs,
//                       and past the per-run name limit on its own lease
//   snapshots           item 2: snapshot-only messages of ~62 MB to one held lease
//   grid                item 4: a 10^9-run grid, alone and concurrently
//   million             item 4: a sweep of 10^6 runs (accepted on main, 3.5 GB)
//   nested              item 4: JSON arrays nested 20 000 deep
//   concurrent-submits  item 4: several large sweeps submitted at once
//   commit-fails        item 7: a CompleteRun that fails in the store, every attempt
//   probes              item 8: out-of-range steps and condition, module rows of flat Q
//
// Thread safety: each function is a process's main.
#pragma once

#include "base/flags.h"
#include "tests/abuse/abuse_rpc.h"

namespace mmrl::abuse {

int Greedy(const Farm& farm, const ParsedArgs& args);
int Poison(const Farm& farm, const ParsedArgs& args);
int Snapshots(const Farm& farm, const ParsedArgs& args);
int Grid(const Farm& farm, const ParsedArgs& args);
int Million(const Farm& farm, const ParsedArgs& args);
int Nested(const Farm& farm, const ParsedArgs& args);
int ConcurrentSubmits(const Farm& farm, const ParsedArgs& args);
int CommitFails(const Farm& farm, const ParsedArgs& args);
int Probes(const Farm& farm, const ParsedArgs& args);

// An integer flag's value, or `fallback` when absent; aborts the process with
// exit 2 on a bad value (these are test tools).
long long IntFlag(const ParsedArgs& args, const std::string& name, long long fallback,
                  long long min, long long max);
// A string flag's value; exit 2 when it is required and absent.
std::string StringFlag(const ParsedArgs& args, const std::string& name, bool required);

}  // namespace mmrl::abuse
