#include "runner/config_diff.h"

#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/message.h"
#include "runner/config.h"

namespace mmrl::runner {
namespace {

using google::protobuf::Message;

// The message of the env (or agent) oneof that is set; nullptr if none.
const Message* SetMember(const v1::RunSpec& spec, const char* oneof) {
  const auto* desc = spec.GetDescriptor();
  const auto* field =
      spec.GetReflection()->GetOneofFieldDescriptor(spec, desc->FindOneofByName(oneof));
  return field == nullptr ? nullptr : &spec.GetReflection()->GetMessage(spec, field);
}

}  // namespace

Params ConfigDiff::all() const {
  Params p = env;
  p.insert(p.end(), agent.begin(), agent.end());
  return p;
}

absl::StatusOr<ConfigDiff> DifferencesFromDefault(v1::RunSpec spec) {
  if (absl::Status s = Resolve(&spec); !s.ok()) return s;
  absl::StatusOr<v1::RunSpec> base = NewRunSpec(spec.experiment(), spec.agent());
  if (!base.ok()) return base.status();
  base->set_trials(1);
  if (absl::Status s = Resolve(&*base); !s.ok()) return s;
  ConfigDiff diff;
  for (const bool env : {true, false}) {
    const Message* mine = SetMember(spec, env ? "env" : "agent_config");
    if (mine == nullptr) continue;
    const auto* desc = mine->GetDescriptor();
    for (int i = 0; i < desc->field_count(); ++i) {
      const std::string name = desc->field(i)->name();
      const std::string key = absl::StrCat(env ? "env." : "agent.", name);
      absl::StatusOr<std::string> a = ParameterText(spec, key);
      absl::StatusOr<std::string> b = ParameterText(*base, key);
      if (!a.ok()) return a.status();
      if (!b.ok()) return b.status();
      if (env) absl::StrAppend(&diff.env_key, name, "=", *a, ";");
      if (*a != *b) (env ? diff.env : diff.agent).emplace_back(name, *a);
    }
  }
  return diff;
}

}  // namespace mmrl::runner
