#include "server/farm/auth.h"

#include <grpcpp/client_context.h>
#include <grpcpp/server_context.h>
#include <sys/stat.h>

#include <cstdlib>
#include <iostream>
#include <ostream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "base/file.h"

namespace mmrl::farm {
namespace {
constexpr char kBearer[] = "Bearer ";
}  // namespace

absl::StatusOr<std::string> ReadTokenFile(const std::string& path, std::ostream* warnings) {
  absl::StatusOr<std::string> text = ReadFile(path, "token file");
  if (!text.ok()) return text.status();
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    return absl::InvalidArgumentError(absl::StrCat("cannot stat token file '", path, "'"));
  }
  if ((st.st_mode & S_IWOTH) != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "token file '", path, "' is world-writable: anyone could change the token (chmod 600)"));
  }
  if ((st.st_mode & (S_IRGRP | S_IROTH)) != 0 && warnings != nullptr) {
    *warnings << "warning: token file '" << path
              << "' is readable by its group or by others (chmod 600)\n";
  }
  std::string token = *text;
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r' || token.back() == ' ' ||
                            token.back() == '\t')) {
    token.pop_back();
  }
  if (token.size() < kMinTokenBytes || token.size() > kMaxTokenBytes) {
    return absl::InvalidArgumentError(absl::StrCat("token file '", path, "' must hold ",
                                                   kMinTokenBytes, "..", kMaxTokenBytes,
                                                   " bytes, has ", token.size()));
  }
  for (char c : token) {
    if (c < 0x21 || c > 0x7e) {
      return absl::InvalidArgumentError(
          absl::StrCat("token file '", path, "' holds a non-printable or space character"));
    }
  }
  return token;
}

absl::StatusOr<std::optional<std::string>> LoadToken(const std::optional<std::string>& flag_path,
                                                     std::ostream& warnings) {
  std::optional<std::string> path = flag_path;
  if (!path) {
    if (const char* env = std::getenv("MMRL_TOKEN_FILE"); env != nullptr && *env != '\0') {
      path = env;
    }
  }
  if (!path) return std::optional<std::string>();
  absl::StatusOr<std::string> token = ReadTokenFile(*path, &warnings);
  if (!token.ok()) return token.status();
  return std::optional<std::string>(std::move(*token));
}

absl::StatusOr<std::optional<std::string>> LoadToken(const std::optional<std::string>& flag_path) {
  return LoadToken(flag_path, std::cerr);
}

void WarnIfPlaintextToken(const std::string& token, bool tls, const std::string& address,
                          const std::string& who, std::ostream& warnings) {
  if (token.empty() || tls || IsLoopbackAddress(address)) return;
  warnings << who << ": warning: the token travels in plaintext (no TLS) to and from " << address
           << "\n";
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
