// Shared by the CLI tests: runs `mmrl` in-process and captures its exit code
// and output streams.
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "client/cli.h"

namespace mmrl::cli::test_support {

struct Result {
  int code;
  std::string out, err;
};

inline Result Cli(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int code = Main(args, out, err);
  return {code, out.str(), err.str()};
}

}  // namespace mmrl::cli::test_support
