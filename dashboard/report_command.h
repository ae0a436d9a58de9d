// `mmrl report --db FILE --out report.html [--sweep NAME]`: the command's
// logic, called from client/cli.cc. Same exit codes as every mmrl command:
// 0 success, 1 failure (the database cannot be read, the file cannot be
// written), 2 bad usage (nothing is read or written).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::dashboard {

// args excludes "mmrl report".
int ReportCommand(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace mmrl::dashboard
