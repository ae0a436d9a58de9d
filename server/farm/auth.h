// Shared-token authentication for the farm, and where binaries find the token.
//
// The token travels as call metadata "authorization: Bearer <token>" (gRPC
// 1.51's auth-metadata processor aborts on insecure servers, so every
// handler checks it itself with CheckToken). The token is never logged.
//
// Thread safety: stateless functions.
#pragma once

#include <optional>
#include <string>

#include "absl/status/statusor.h"

namespace grpc {
class ServerContext;
class ClientContext;
}  // namespace grpc

namespace mmrl::farm {

inline constexpr char kAuthMetadataKey[] = "authorization";
inline constexpr size_t kMaxTokenBytes = 4096;

// Reads a token file: its content without trailing whitespace, 1..4096
// printable ASCII bytes. The error names the file, never the content.
absl::StatusOr<std::string> ReadTokenFile(const std::string& path);

// The token from `flag_path` (--token-file) if given, else from the file
// named by $MMRL_TOKEN_FILE if set, else none.
absl::StatusOr<std::optional<std::string>> LoadToken(const std::optional<std::string>& flag_path);

// OK when `expected` is empty (no token configured) or the call carries it;
// UNAUTHENTICATED otherwise. Compares in constant time.
absl::Status CheckToken(const grpc::ServerContext& context, const std::string& expected);

// Adds the token (if any) to an outgoing call.
void AttachToken(grpc::ClientContext* context, const std::string& token);

// True for 127.0.0.0/8, ::1, [::1] and "localhost" listen addresses
// ("HOST:PORT").
bool IsLoopbackAddress(const std::string& host_port);

}  // namespace mmrl::farm
