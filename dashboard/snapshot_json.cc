// The two JSON array forms the store keeps in text columns: a snapshot's or
// trace's numbers (null for NaN) and a trace's column names
// (dashboard/report_data.h).
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "dashboard/report_data.h"

namespace mmrl::dashboard {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

absl::StatusOr<std::vector<double>> ParseNumberArray(const std::string& json) {
  std::vector<double> values;
  const char* p = json.c_str();
  auto skip = [&] {
    while (*p == ' ' || *p == '\n' || *p == '\t' || *p == '\r') ++p;
  };
  skip();
  if (*p != '[') return absl::InvalidArgumentError("not a JSON array");
  ++p;
  skip();
  if (*p == ']') return values;
  for (;;) {
    skip();
    if (std::string_view(p).substr(0, 4) == "null") {
      values.push_back(kNaN);
      p += 4;
    } else {
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p) return absl::InvalidArgumentError("not a number in a JSON array");
      values.push_back(v);
      p = end;
    }
    skip();
    if (*p == ',') {
      ++p;
      continue;
    }
    if (*p == ']') break;
    return absl::InvalidArgumentError("malformed JSON array");
  }
  return values;
}

absl::StatusOr<std::vector<std::string>> ParseStringArray(const std::string& json) {
  std::vector<std::string> out;
  size_t i = 0;
  auto skip = [&] {
    while (i < json.size() &&
           (json[i] == ' ' || json[i] == '\n' || json[i] == '\t' || json[i] == '\r'))
      ++i;
  };
  skip();
  if (i >= json.size() || json[i] != '[') return absl::InvalidArgumentError("not a JSON array");
  ++i;
  skip();
  if (i < json.size() && json[i] == ']') return out;
  for (;;) {
    skip();
    if (i >= json.size() || json[i] != '"') return absl::InvalidArgumentError("not a string");
    ++i;
    std::string s;
    for (;;) {
      if (i >= json.size()) return absl::InvalidArgumentError("unterminated string");
      const char c = json[i++];
      if (c == '"') break;
      if (c == '\\') {
        if (i >= json.size() || (json[i] != '"' && json[i] != '\\'))
          return absl::InvalidArgumentError("unsupported escape in a string");
        s += json[i++];
      } else {
        s += c;
      }
    }
    out.push_back(std::move(s));
    skip();
    if (i < json.size() && json[i] == ',') {
      ++i;
      continue;
    }
    if (i < json.size() && json[i] == ']') break;
    return absl::InvalidArgumentError("malformed JSON array");
  }
  return out;
}

}  // namespace mmrl::dashboard
