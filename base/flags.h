// A small command-line flag parser: `--name value`, `--name=value`, repeated
// flags, positional arguments, and `--help`. Errors are messages for the user.
// Shared by every binary (`mmrl` and its commands, mmrl-coordinator,
// mmrl-worker); stateless, so safe from any thread.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace mmrl {

struct FlagSpec {
  std::string name;   // without dashes: "seed"
  std::string value;  // placeholder for the help text: "N"; empty for a switch
  std::string help;
  bool repeated = false;
};

struct ParsedArgs {
  std::map<std::string, std::vector<std::string>> flags;  // name -> values ("" for switches)
  std::vector<std::string> positional;
  bool help = false;

  bool Has(const std::string& name) const { return flags.count(name) > 0; }
  // The last value of a flag, if given.
  std::optional<std::string> Get(const std::string& name) const;
};

// Parses args against the specs. INVALID_ARGUMENT for an unknown flag, a
// missing value, or a non-repeated flag given twice.
absl::StatusOr<ParsedArgs> ParseArgs(const std::vector<std::string>& args,
                                     const std::vector<FlagSpec>& specs);

// "  --seed N        the run's seed" lines for a help text.
std::string FlagHelp(const std::vector<FlagSpec>& specs);

// Strict number parsing for flag values: the whole text must be the number.
absl::StatusOr<long long> ParseInt(const std::string& flag, const std::string& text, long long min,
                                   long long max);

// A listen or connect address "HOST:PORT" ("[IPV6]:PORT" for IPv6): a
// non-empty host (no spaces) and a port of decimal digits in 0..65535 (port 0
// lets a server pick one). INVALID_ARGUMENT names the flag and the value.
absl::Status CheckHostPort(const std::string& flag, const std::string& address);

}  // namespace mmrl
