// Reading a whole file into memory: the sweep files, token files and PEM
// certificates the binaries are given by path. Stateless; safe from any thread.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace mmrl {

// The bytes of the file at `path`, unchanged (binary). If it cannot be opened:
// INVALID_ARGUMENT "cannot read <what> '<path>'", where `what` names the file
// for the user ("token file"; empty: "cannot read '<path>'").
absl::StatusOr<std::string> ReadFile(const std::string& path, const std::string& what = "");

}  // namespace mmrl
