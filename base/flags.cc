#include "base/flags.h"

#include <cerrno>
#include <cstdlib>

#include "absl/strings/str_cat.h"

namespace mmrl {

std::optional<std::string> ParsedArgs::Get(const std::string& name) const {
  auto it = flags.find(name);
  if (it == flags.end() || it->second.empty()) return std::nullopt;
  return it->second.back();
}

absl::StatusOr<ParsedArgs> ParseArgs(const std::vector<std::string>& args,
                                     const std::vector<FlagSpec>& specs) {
  ParsedArgs parsed;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      parsed.help = true;
      continue;
    }
    if (a.rfind("--", 0) != 0 || a == "--") {
      if (a.size() > 1 && a[0] == '-' && a != "-") {
        return absl::InvalidArgumentError(absl::StrCat("unknown option '", a, "'"));
      }
      parsed.positional.push_back(a);
      continue;
    }
    std::string name = a.substr(2);
    std::optional<std::string> value;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const FlagSpec* spec = nullptr;
    for (const FlagSpec& s : specs) {
      if (s.name == name) spec = &s;
    }
    if (spec == nullptr)
      return absl::InvalidArgumentError(absl::StrCat("unknown option '--", name, "'"));
    if (spec->value.empty()) {
      if (value)
        return absl::InvalidArgumentError(absl::StrCat("option '--", name, "' takes no value"));
      value = "";
    } else if (!value) {
      if (i + 1 >= args.size()) {
        return absl::InvalidArgumentError(
            absl::StrCat("option '--", name, "' needs a value (", spec->value, ")"));
      }
      value = args[++i];
    }
    auto& values = parsed.flags[name];
    if (!values.empty() && !spec->repeated) {
      return absl::InvalidArgumentError(absl::StrCat("option '--", name, "' given twice"));
    }
    values.push_back(*value);
  }
  return parsed;
}

std::string FlagHelp(const std::vector<FlagSpec>& specs) {
  std::string out;
  for (const FlagSpec& s : specs) {
    std::string left = "  --" + s.name + (s.value.empty() ? "" : " " + s.value);
    if (left.size() < 26)
      left.resize(26, ' ');
    else
      left += "  ";
    absl::StrAppend(&out, left, s.help, s.repeated ? " (repeatable)" : "", "\n");
  }
  return out;
}

absl::StatusOr<long long> ParseInt(const std::string& flag, const std::string& text, long long min,
                                   long long max) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE || v < min || v > max) {
    return absl::InvalidArgumentError(absl::StrCat("--", flag, " must be an integer in [", min,
                                                   ", ", max, "], got '", text, "'"));
  }
  return v;
}

absl::Status CheckHostPort(const std::string& flag, const std::string& address) {
  auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", flag, " must be HOST:PORT (", why, "), got '", address, "'"));
  };
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos) return bad("no port");
  const std::string host = address.substr(0, colon), port = address.substr(colon + 1);
  if (host.empty() || host == "[]") return bad("no host");
  if (host.find_first_of(" \t\n") != std::string::npos) return bad("a space in the host");
  if (host.front() == '[' ? host.back() != ']' : host.find(':') != std::string::npos) {
    return bad("an IPv6 host goes in brackets");
  }
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) > 65535) {
    return bad("the port must be 0..65535");
  }
  return absl::OkStatus();
}

}  // namespace mmrl
