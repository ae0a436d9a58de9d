// Shared-token authentication for the farm, and where binaries find the token.
//
// The token travels as call metadata "authorization: Bearer <token>" (gRPC
// 1.51's auth-metadata processor aborts on insecure servers, so every
// handler checks it itself with CheckToken). The token is never logged.
//
// Thread safety: stateless functions.
#pragma once

#include <optional>
#include <ostream>
#include <string>

#include "absl/status/statusor.h"

namespace grpc {
class ServerContext;
class ClientContext;
}  // namespace grpc

namespace mmrl::farm {

inline constexpr char kAuthMetadataKey[] = "authorization";
inline constexpr size_t kMinTokenBytes = 16;
inline constexpr size_t kMaxTokenBytes = 4096;

// Reads a token file: its content without trailing whitespace, 16..4096
// printable ASCII bytes. A world-writable file is refused (anyone could
// change the token); a group- or world-readable one is accepted with a
// warning on `warnings` (if not null) naming the file. Errors name the file,
// never the content.
absl::StatusOr<std::string> ReadTokenFile(const std::string& path,
                                          std::ostream* warnings = nullptr);

// The token from `flag_path` (--token-file) if given, else from the file
// named by $MMRL_TOKEN_FILE if set, else none; ReadTokenFile's warnings go to
// `warnings`.
absl::StatusOr<std::optional<std::string>> LoadToken(const std::optional<std::string>& flag_path,
                                                     std::ostream& warnings);
// As above, warnings to std::cerr.
absl::StatusOr<std::optional<std::string>> LoadToken(const std::optional<std::string>& flag_path);

// Writes a warning to `warnings` when a token is sent or served without TLS
// to or on a non-loopback `address` (where anyone on the path can read it).
void WarnIfPlaintextToken(const std::string& token, bool tls, const std::string& address,
                          const std::string& who, std::ostream& warnings);

// OK when `expected` is empty (no token configured) or the call carries it;
// UNAUTHENTICATED otherwise. Compares in constant time.
absl::Status CheckToken(const grpc::ServerContext& context, const std::string& expected);

// Adds the token (if any) to an outgoing call.
void AttachToken(grpc::ClientContext* context, const std::string& token);

// True for 127.0.0.0/8, ::1, [::1] and "localhost" listen addresses
// ("HOST:PORT").
bool IsLoopbackAddress(const std::string& host_port);

}  // namespace mmrl::farm
