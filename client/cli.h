// The `mmrl` command line: parses arguments, runs a command, returns the
// process exit code (base/exit_codes.h). Kept apart from main() so that tests
// drive it in-process.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::cli {

// args excludes the program name. Normal output goes to `out`; errors,
// warnings and progress go to `err`.
int Main(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
