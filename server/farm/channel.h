// Client-side channels to a coordinator, for the worker and the CLI.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace grpc {
class Channel;
}  // namespace grpc

namespace mmrl::farm {

// A channel to HOST:PORT: plaintext, or TLS verified against the PEM CA
// bundle in `tls_ca_file` when it is non-empty. Messages of any size are
// received; the coordinator enforces its own limit on what it accepts.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const std::string& target,
                                                           const std::string& tls_ca_file);

}  // namespace mmrl::farm
