// Escaping for the report page, and a small JSON writer for the chart specs.
//
// Everything that comes from a results database (sweep names, run keys,
// configuration text) goes through one of these before it reaches the page:
//   EscapeHtml   for element text and quoted attribute values;
//   JsonString   for a JSON string literal that is embedded in a <script>
//                element: besides JSON's own escapes it writes <, >, & and the
//                JS line separators U+2028/U+2029 as \uXXXX, so no text can
//                close the script element or open a comment in it.
// Both replace invalid UTF-8 with U+FFFD, so the page is always valid UTF-8.
// Pure functions, thread-safe.
#pragma once

#include <string>
#include <string_view>

namespace mmrl::dashboard {

std::string EscapeHtml(std::string_view text);
std::string JsonString(std::string_view text);
// A finite double as the shortest text with `digits` significant digits
// ("%.*g"); NaN and infinities as JSON null.
std::string JsonNumber(double value, int digits = 6);

// Builds compact JSON text. The caller keeps the structure balanced;
// separators are inserted automatically.
//   JsonWriter w; w.BeginObject(); w.Key("a"); w.Number(1); w.EndObject();
class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view key);
  JsonWriter& String(std::string_view value);
  JsonWriter& Number(double value, int digits = 6);
  JsonWriter& Int(long long value);
  JsonWriter& Bool(bool value);
  JsonWriter& Null();
  // Inserts already-valid JSON text (e.g. a nested spec) as one value.
  JsonWriter& Raw(std::string_view json);

  const std::string& str() const { return out_; }
  std::string Take() { return std::move(out_); }

 private:
  void Separate();
  std::string out_;
  bool need_comma_ = false;
};

}  // namespace mmrl::dashboard
