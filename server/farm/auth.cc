#include "server/farm/auth.h"

#include <grpcpp/client_context.h>
#include <grpcpp/server_context.h>

#include <cstdlib>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "base/file.h"

namespace mmrl::farm {
namespace {
constexpr char kBearer[] = "Bearer ";
}  // namespace

absl::StatusOr<std::string> ReadTokenFile(const std::string& path) {
  absl::StatusOr<std::string> text = ReadFile(path, "token file");
  if (!text.ok()) return text.status();
  std::string token = *text;
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r' || token.back() == ' ' ||
                            token.back() == '\t')) {
    token.pop_back();
  }
  if (token.empty() || token.size() > kMaxTokenBytes) {
    return absl::InvalidArgumentError(absl::StrCat("token file '", path, "' must hold 1..",
                                                   kMaxTokenBytes, " bytes, has ", token.size()));
  }
  for (char c : token) {
    if (c < 0x21 || c > 0x7e) {
      return absl::InvalidArgumentError(
          absl::StrCat("token file '", path, "' holds a non-printable or space character"));
    }
  }
  return token;
}

absl::StatusOr<std::optional<std::string>> LoadToken(const std::optional<std::string>& flag_path) {
  std::optional<std::string> path = flag_path;
  if (!path) {
    if (const char* env = std::getenv("MMRL_TOKEN_FILE"); env != nullptr && *env != '\0') {
      path = env;
    }
  }
  if (!path) return std::optional<std::string>();
  absl::StatusOr<std::string> token = ReadTokenFile(*path);
  if (!token.ok()) return token.status();
  return std::optional<std::string>(std::move(*token));
}

absl::Status CheckToken(const grpc::ServerContext& context, const std::string& expected) {
  if (expected.empty()) return absl::OkStatus();
  const auto& metadata = context.client_metadata();
  auto it = metadata.find(kAuthMetadataKey);
  if (it == metadata.end()) return absl::UnauthenticatedError("missing token");
  const std::string_view got(it->second.data(), it->second.size());
  const std::string want = absl::StrCat(kBearer, expected);
  // Constant time in the content (the length is not secret).
  unsigned diff = got.size() == want.size() ? 0u : 1u;
  for (size_t i = 0; i < want.size(); ++i) {
    diff |= static_cast<unsigned char>(want[i]) ^
            static_cast<unsigned char>(i < got.size() ? got[i] : 0);
  }
  if (diff != 0) return absl::UnauthenticatedError("wrong token");
  return absl::OkStatus();
}

void AttachToken(grpc::ClientContext* context, const std::string& token) {
  if (!token.empty()) context->AddMetadata(kAuthMetadataKey, absl::StrCat(kBearer, token));
}

bool IsLoopbackAddress(const std::string& host_port) {
  if (host_port.empty()) return false;
  std::string host = host_port;
  if (const size_t colon = host.rfind(':'); colon != std::string::npos && host[0] != '[') {
    host = host.substr(0, colon);
  } else if (host[0] == '[') {
    host = host.substr(1, host.find(']') - 1);
  }
  if (host == "localhost" || host == "::1") return true;
  return absl::StartsWith(host, "127.") &&
         host.find_first_not_of("0123456789.") == std::string::npos;
}

}  // namespace mmrl::farm
