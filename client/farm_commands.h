// The `mmrl` commands of the farm: submit, status, list, cancel, watch (they
// talk to a coordinator over gRPC), query (read-only SQL on a results
// database) and local (a coordinator and workers in this process, over an
// in-process channel, on the same code paths as the separate binaries).
// Exit codes as in base/exit_codes.h; bad usage writes nothing.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace mmrl::cli {

int CmdSubmit(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdStatus(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdList(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdCancel(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdWatch(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdQuery(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdLocal(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
