// `mmrl keys`: every `--set` key of an (experiment, agent), with its type,
// default, unit and meaning (runner/config_fields.h: the fields of
// config.proto, their comments and the resolved defaults).
#include <ostream>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "base/exit_codes.h"
#include "base/flags.h"
#include "client/compare_commands.h"
#include "runner/config.h"
#include "runner/config_fields.h"

namespace mmrl::cli {
namespace {

const std::vector<FlagSpec> kFlags = {
    {"experiment", "NAME", "only this experiment's agents (default: every experiment)"},
    {"agent", "NAME", "only this agent (default: every agent of the experiment)"},
};

int Usage(std::ostream& err, const std::string& message) {
  err << "mmrl keys: " << message << "\ntry 'mmrl keys --help'\n";
  return kExitUsage;
}

}  // namespace

int CmdKeys(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  absl::StatusOr<ParsedArgs> args = ParseArgs(argv, kFlags);
  if (!args.ok()) return Usage(err, std::string(args.status().message()));
  if (args->help) {
    out << "usage: mmrl keys [--experiment NAME] [--agent NAME]\n\nLists every key that "
           "`--set KEY=VALUE` (and a sweep's `set` and `grid`) accepts, per (experiment, agent): "
           "env keys (the task) then agent keys, each with its type, default (the resolved "
           "default of that agent: presets included), unit and meaning (proto/mmrl/v1/"
           "config.proto). A key may be written env.KEY or agent.KEY.\n\noptions:\n"
        << FlagHelp(kFlags);
    return kExitOk;
  }
  if (!args->positional.empty())
    return Usage(err, "unexpected argument '" + args->positional[0] + "'");
  std::vector<std::string> experiments = runner::KnownExperiments();
  if (std::optional<std::string> e = args->Get("experiment")) experiments = {*e};
  const std::optional<std::string> agent = args->Get("agent");
  if (agent && !args->Get("experiment")) {
    // The experiment of the agent (agent names are unique across experiments).
    experiments.clear();
    for (const std::string& e : runner::KnownExperiments()) {
      for (const std::string& a : runner::KnownAgents(e)) {
        if (a == *agent) experiments.push_back(e);
      }
    }
    if (experiments.empty()) experiments = {runner::KnownExperiments()[0]};  // error below
  }
  bool first = true;
  for (const std::string& e : experiments) {
    std::vector<std::string> agents = runner::KnownAgents(e);
    if (agent) agents = {*agent};
    if (agents.empty()) agents = {""};  // an unknown experiment: the error below
    for (const std::string& a : agents) {
      absl::StatusOr<std::vector<runner::KeyDoc>> keys = runner::KeyDocs(e, a);
      if (!keys.ok()) return Usage(err, std::string(keys.status().message()));
      out << (first ? "" : "\n") << e << "/" << a << ":\n";
      first = false;
      out << absl::StrFormat("  %-5s %-22s %-8s %-12s %-8s %s\n", "scope", "key", "type", "default",
                             "unit", "meaning");
      for (const runner::KeyDoc& k : *keys) {
        const bool is_enum = k.type.rfind("enum", 0) == 0;
        out << absl::StrFormat("  %-5s %-22s %-8s %-12s %-8s %s%s\n", k.scope, k.key,
                               is_enum ? "enum" : k.type, k.default_value,
                               k.unit.empty() ? "-" : k.unit, k.meaning,
                               is_enum ? " [" + k.type.substr(6) + "]" : "");
      }
    }
  }
  return kExitOk;
}

}  // namespace mmrl::cli
