// `mmrl report --db FILE --out report.html [--sweep NAME]`: writes the static
// HTML report of a results database, built by the report library
// (dashboard/report.h); called from client/cli.cc. Exit codes as every mmrl
// command (base/exit_codes.h): 0 success, 1 failure (the database cannot be
// read, the file cannot be written), 2 bad usage (nothing is read or written).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::cli {

// argv excludes "mmrl report".
int CmdReport(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
