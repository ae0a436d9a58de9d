// `mmrl claims --db FILE [--sweep NAME]`: prints, per claim of the sweeps in
// a results database (sweep.proto `Claim`, decided by claims/evaluate.h), its
// name, source, statistic, arms, seeds used, interval, p-values and verdict
// (Holm across the sweep's claims). Called from client/cli.cc. Exit codes as
// every mmrl command (base/exit_codes.h): 0 printed (also when no sweep has
// claims), 1 the database cannot be read or the sweep is not in it, 2 bad
// usage (nothing is read).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::cli {

// argv excludes "mmrl claims".
int CmdClaims(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
