// `mmrl export`, `mmrl diff` and `mmrl keys`: the commands that take results
// out of a store and put two of its runs (or configurations) side by side,
// and the list of every `--set` key. Each returns the process exit code
// (base/exit_codes.h); bad usage (an unknown format, sweep or run) writes
// nothing and exits 2.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::cli {

int CmdExport(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int CmdDiff(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int CmdKeys(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
