// The `mmrl` command line: parses arguments, runs a command, returns the
// process exit code. Kept apart from main() so that tests drive it in-process.
//
// Exit codes scripts can rely on:
//   0  success
//   1  the command ran and failed (I/O or database error, a run failed)
//   2  bad usage: unknown command or flag, bad value, bad sweep or config;
//      nothing was written
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// args excludes the program name. Normal output goes to `out`; errors,
// warnings and progress go to `err`.
int Main(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
