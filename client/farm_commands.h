// The `mmrl` commands of the farm: submit, status, list, cancel, resume,
// retry, watch (they talk to a coordinator over gRPC; resume and retry also
// to a results database with --db), query (read-only SQL on a results
// database) and local (a coordinator and workers in this process, over an
// in-process channel, on the same code paths as the separate binaries).
// Exit codes as in base/exit_codes.h; bad usage writes nothing.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "mmrl/v1/sweep.pb.h"

namespace mmrl::cli {

int CmdSubmit(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdStatus(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdList(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdCancel(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdWatch(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdQuery(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdLocal(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdResume(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);
int CmdRetry(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err);

// `--dry-run` on a results database (run-sweep, local): prints the
// difference between `sweep` (planned as a resubmission is: adaptive studies
// keep their stored seeds; at most `max_runs` runs) and the sweep stored in
// `db_path` (store/sweep_plan.h's DiffPlan), read read-only; a missing file is
// an empty store and is not created. Nothing is written. 0, or 2 (bad usage)
// with the refusal of a changed sweep, or 1 if the store cannot be read.
int DryRunOnStore(const std::string& command, const v1::Sweep& sweep, size_t max_runs,
                  const std::string& db_path, std::ostream& out, std::ostream& err);

}  // namespace mmrl::cli
