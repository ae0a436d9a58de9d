#include "runner/config_fields.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/descriptor.pb.h"
#include "google/protobuf/message.h"
#include "runner/config.h"

namespace mmrl::runner {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

// proto/mmrl/v1/config.proto as a FileDescriptorSet with its comments.
constexpr unsigned char kConfigDescriptorSet[] = {
#include "mmrl/v1/config_docs.inc"
};

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The message of the env (or agent) oneof that is set; nullptr if none.
const Message* SetMember(const v1::RunSpec& spec, const char* oneof) {
  const auto* field = spec.GetReflection()->GetOneofFieldDescriptor(
      spec, spec.GetDescriptor()->FindOneofByName(oneof));
  return field == nullptr ? nullptr : &spec.GetReflection()->GetMessage(spec, field);
}

std::string ValueText(const Message& m, const FieldDescriptor* f) {
  const auto* r = m.GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return ShortestDouble(r->GetDouble(m, f));
    case FieldDescriptor::CPPTYPE_INT32:
      return std::to_string(r->GetInt32(m, f));
    case FieldDescriptor::CPPTYPE_BOOL:
      return r->GetBool(m, f) ? "true" : "false";
    case FieldDescriptor::CPPTYPE_ENUM:
      return Lower(r->GetEnum(m, f)->name());
    default:
      return "";
  }
}

// Field full name ("mmrl.v1.HuntingConfig.catch_rule") -> its comment, the
// lines joined by spaces.
const std::map<std::string, std::string>& FieldComments() {
  static const std::map<std::string, std::string> comments = [] {
    std::map<std::string, std::string> out;
    google::protobuf::FileDescriptorSet set;
    if (!set.ParseFromArray(kConfigDescriptorSet, sizeof kConfigDescriptorSet)) return out;
    for (const auto& file : set.file()) {
      for (const auto& loc : file.source_code_info().location()) {
        // [4 message_type, m, 2 field, f]
        if (loc.path_size() != 4 || loc.path(0) != 4 || loc.path(2) != 2) continue;
        const auto& message = file.message_type(loc.path(1));
        const auto& field = message.field(loc.path(3));
        std::string text = loc.leading_comments() + " " + loc.trailing_comments();
        std::string joined;
        for (char c : text) {
          if (c == '\n') c = ' ';
          if (c == ' ' && (joined.empty() || joined.back() == ' ')) continue;
          joined += c;
        }
        while (!joined.empty() && joined.back() == ' ') joined.pop_back();
        out[absl::StrCat(file.package(), ".", message.name(), ".", field.name())] = joined;
      }
    }
    return out;
  }();
  return comments;
}

// Splits "mass, unit: kg (1)" into the unit ("kg") and the rest ("mass (1)"):
// the unit ends at a comma, a semicolon, " (" or " [".
void SplitUnit(const std::string& comment, std::string* unit, std::string* meaning) {
  const size_t at = comment.find("unit: ");
  if (at == std::string::npos) {
    *meaning = comment;
    return;
  }
  size_t end = comment.size();
  for (const char* stop : {",", ";", " (", " ["}) end = std::min(end, comment.find(stop, at + 6));
  *unit = comment.substr(at + 6, end - at - 6);
  while (!unit->empty() && unit->back() == ' ') unit->pop_back();
  std::string before = comment.substr(0, at);
  while (!before.empty() && (before.back() == ' ' || before.back() == ',')) before.pop_back();
  std::string after = comment.substr(end);
  if (!after.empty() && (after[0] == ',' || after[0] == ';')) after = after.substr(1);
  while (!after.empty() && after[0] == ' ') after = after.substr(1);
  *meaning = after.empty() ? before : absl::StrCat(before, before.empty() ? "" : " ", after);
}

std::string TypeText(const FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return "double";
    case FieldDescriptor::CPPTYPE_INT32:
      return "int";
    case FieldDescriptor::CPPTYPE_BOOL:
      return "bool";
    case FieldDescriptor::CPPTYPE_ENUM: {
      std::vector<std::string> names;
      for (int i = 0; i < f->enum_type()->value_count(); ++i)
        names.push_back(Lower(f->enum_type()->value(i)->name()));
      return "enum: " + absl::StrJoin(names, " | ");
    }
    default:
      return f->cpp_type_name();
  }
}

}  // namespace

std::string ShortestDouble(double x) {
  char buf[64];
  // The shortest text that reads back as x, fixed or scientific, whichever
  // is shorter (C++17 std::to_chars: 20 -> "20", 1e-12 -> "1e-12").
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

absl::StatusOr<std::vector<FlatField>> FlatConfig(v1::RunSpec spec) {
  if (spec.trials() < 1) spec.set_trials(1);  // trials are not configuration
  if (absl::Status s = Resolve(&spec); !s.ok()) return s;
  std::vector<FlatField> out;
  for (const bool env : {true, false}) {
    const Message* m = SetMember(spec, env ? "env" : "agent_config");
    if (m == nullptr) continue;
    const auto* d = m->GetDescriptor();
    for (int i = 0; i < d->field_count(); ++i) {
      const FieldDescriptor* f = d->field(i);
      out.push_back({f->name(), env ? "env" : "agent", ValueText(*m, f),
                     f->cpp_type() == FieldDescriptor::CPPTYPE_ENUM});
    }
  }
  return out;
}

absl::StatusOr<std::vector<KeyDoc>> KeyDocs(const std::string& experiment,
                                            const std::string& agent) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec(experiment, agent);
  if (!spec.ok()) return spec.status();
  absl::StatusOr<std::vector<FlatField>> defaults = FlatConfig(*spec);
  if (!defaults.ok()) return defaults.status();
  std::vector<KeyDoc> out;
  size_t next = 0;
  for (const bool env : {true, false}) {
    const Message* m = SetMember(*spec, env ? "env" : "agent_config");
    if (m == nullptr) continue;
    const auto* d = m->GetDescriptor();
    for (int i = 0; i < d->field_count(); ++i, ++next) {
      const FieldDescriptor* f = d->field(i);
      KeyDoc k;
      k.key = f->name();
      k.scope = env ? "env" : "agent";
      k.type = TypeText(f);
      k.default_value = (*defaults)[next].value;
      const auto it = FieldComments().find(f->full_name());
      SplitUnit(it == FieldComments().end() ? "" : it->second, &k.unit, &k.meaning);
      out.push_back(std::move(k));
    }
  }
  return out;
}

}  // namespace mmrl::runner
