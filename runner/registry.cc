#include "runner/registry.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/hunting/hunting_run.h"
#include "core/pendulum/actor_critic.h"
#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"
#include "core/util/check.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/util/json_util.h"
#include "runner/config.h"
#include "runner/hunting_config.h"
#include "runner/pendulum_config.h"

namespace mmrl::runner {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

struct Entry {
  const char* experiment;
  const char* agent;
  // Sets the oneofs of *spec to this pair's (empty) messages if unset.
  void (*init)(v1::RunSpec*);
  const Message& (*env)(const v1::RunSpec&);
  Message* (*mutable_env)(v1::RunSpec*);
  const Message& (*agent_config)(const v1::RunSpec&);
  Message* (*mutable_agent_config)(v1::RunSpec*);
  // Fills unset fields with core defaults; returns "" or what is invalid.
  std::string (*resolve)(v1::RunSpec*);
  std::unique_ptr<Run> (*make)(const v1::RunSpec&);
};

template <class Agent, class Config>
std::string ResolveHunting(v1::RunSpec* spec, Config* agent_config) {
  const hunting::HuntingOptions env = FromProto(spec->hunting());
  const typename Agent::Options agent = FromProto(*agent_config);
  if (std::string err = env.Validate(); !err.empty()) return "env: " + err;
  if (std::string err = agent.Validate(); !err.empty()) return "agent: " + err;
  ToProto(env, spec->mutable_hunting());
  ToProto(agent, agent_config);
  return "";
}

template <class Agent, class Config>
std::unique_ptr<Run> MakeHunting(const v1::RunSpec& spec, const Config& agent_config) {
  return std::make_unique<hunting::HuntingRun<Agent>>(FromProto(spec.hunting()),
                                                      FromProto(agent_config), spec.seed());
}

// The mlqc preset also picks the task's control cost when the env leaves it unset.
std::string ResolveMlqc(v1::RunSpec* spec) {
  pendulum::PendulumOptions env = FromProto(spec->pendulum());
  if (!spec->pendulum().has_control_cost()) env.R = PresetControlCost(spec->mlqc().preset());
  const pendulum::MlqcOptions agent = FromProto(spec->mlqc());
  if (std::string err = env.Validate(); !err.empty()) return "env: " + err;
  if (std::string err = agent.Validate(); !err.empty()) return "agent: " + err;
  ToProto(env, spec->mutable_pendulum());
  ToProto(agent, spec->mutable_mlqc());
  return "";
}

std::string ResolveActorCritic(v1::RunSpec* spec) {
  const pendulum::PendulumOptions env = FromProto(spec->pendulum());
  const pendulum::ActorCriticOptions agent = FromProto(spec->actor_critic());
  if (std::string err = env.Validate(); !err.empty()) return "env: " + err;
  if (std::string err = agent.Validate(); !err.empty()) return "agent: " + err;
  ToProto(env, spec->mutable_pendulum());
  ToProto(agent, spec->mutable_actor_critic());
  return "";
}

template <class Agent, class Config>
std::unique_ptr<Run> MakePendulum(const v1::RunSpec& spec, const Config& agent_config) {
  return std::make_unique<pendulum::PendulumRun<Agent>>(
      FromProto(spec.pendulum()), FromProto(agent_config), spec.seed(),
      std::vector<int>(spec.trace_trials().begin(), spec.trace_trials().end()));
}

const Entry kEntries[] = {
    {"hunting", "flat-q",
     [](v1::RunSpec* s) {
       s->mutable_hunting();
       s->mutable_flat_q();
     },
     [](const v1::RunSpec& s) -> const Message& { return s.hunting(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_hunting(); },
     [](const v1::RunSpec& s) -> const Message& { return s.flat_q(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_flat_q(); },
     [](v1::RunSpec* s) { return ResolveHunting<hunting::FlatQAgent>(s, s->mutable_flat_q()); },
     [](const v1::RunSpec& s) { return MakeHunting<hunting::FlatQAgent>(s, s.flat_q()); }},
    {"hunting", "cql",
     [](v1::RunSpec* s) {
       s->mutable_hunting();
       s->mutable_cql();
     },
     [](const v1::RunSpec& s) -> const Message& { return s.hunting(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_hunting(); },
     [](const v1::RunSpec& s) -> const Message& { return s.cql(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_cql(); },
     [](v1::RunSpec* s) { return ResolveHunting<hunting::CqlAgent>(s, s->mutable_cql()); },
     [](const v1::RunSpec& s) { return MakeHunting<hunting::CqlAgent>(s, s.cql()); }},
    {"hunting", "mmrl",
     [](v1::RunSpec* s) {
       s->mutable_hunting();
       s->mutable_mmrl();
     },
     [](const v1::RunSpec& s) -> const Message& { return s.hunting(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_hunting(); },
     [](const v1::RunSpec& s) -> const Message& { return s.mmrl(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_mmrl(); },
     [](v1::RunSpec* s) { return ResolveHunting<hunting::MmrlAgent>(s, s->mutable_mmrl()); },
     [](const v1::RunSpec& s) { return MakeHunting<hunting::MmrlAgent>(s, s.mmrl()); }},
    {"pendulum", "mlqc",
     [](v1::RunSpec* s) {
       s->mutable_pendulum();
       s->mutable_mlqc();
     },
     [](const v1::RunSpec& s) -> const Message& { return s.pendulum(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_pendulum(); },
     [](const v1::RunSpec& s) -> const Message& { return s.mlqc(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_mlqc(); }, ResolveMlqc,
     [](const v1::RunSpec& s) { return MakePendulum<pendulum::MlqcAgent>(s, s.mlqc()); }},
    {"pendulum", "actor-critic",
     [](v1::RunSpec* s) {
       s->mutable_pendulum();
       s->mutable_actor_critic();
     },
     [](const v1::RunSpec& s) -> const Message& { return s.pendulum(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_pendulum(); },
     [](const v1::RunSpec& s) -> const Message& { return s.actor_critic(); },
     [](v1::RunSpec* s) -> Message* { return s->mutable_actor_critic(); }, ResolveActorCritic,
     [](const v1::RunSpec& s) {
       return MakePendulum<pendulum::ActorCriticAgent>(s, s.actor_critic());
     }},
};

const Entry* Find(const std::string& experiment, const std::string& agent) {
  for (const Entry& e : kEntries) {
    if (experiment == e.experiment && agent == e.agent) return &e;
  }
  return nullptr;
}

absl::StatusOr<const Entry*> FindOrError(const std::string& experiment, const std::string& agent) {
  const auto& experiments = KnownExperiments();
  if (std::find(experiments.begin(), experiments.end(), experiment) == experiments.end()) {
    return absl::InvalidArgumentError(absl::StrCat("unknown experiment '", experiment,
                                                   "'; known: ", absl::StrJoin(experiments, ", ")));
  }
  const Entry* e = Find(experiment, agent);
  if (e == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown agent '", agent, "' for experiment '", experiment,
                     "'; known: ", absl::StrJoin(KnownAgents(experiment), ", ")));
  }
  return e;
}

// Splits "env.x" / "agent.x" / "x" into (scope, field name).
std::pair<std::string, std::string> SplitKey(const std::string& key) {
  for (const char* scope : {"env.", "agent."}) {
    const size_t n = std::char_traits<char>::length(scope);
    if (key.compare(0, n, scope) == 0) return {std::string(scope, n - 1), key.substr(n)};
  }
  return {"", key};
}

std::vector<std::string> FieldNames(const Message& m) {
  std::vector<std::string> names;
  const auto* d = m.GetDescriptor();
  for (int i = 0; i < d->field_count(); ++i) names.push_back(d->field(i)->name());
  return names;
}

// Locates the message and field a key names.
absl::StatusOr<std::pair<Message*, const FieldDescriptor*>> Locate(const Entry& e,
                                                                   v1::RunSpec* spec,
                                                                   const std::string& key) {
  const auto [scope, name] = SplitKey(key);
  Message* env = e.mutable_env(spec);
  Message* agent = e.mutable_agent_config(spec);
  for (Message* m : {env, agent}) {
    if (!scope.empty() && (scope == "env") != (m == env)) continue;
    if (const FieldDescriptor* f = m->GetDescriptor()->FindFieldByName(name)) {
      return std::make_pair(m, f);
    }
  }
  std::vector<std::string> known;
  for (const std::string& n : FieldNames(*env)) known.push_back("env." + n);
  for (const std::string& n : FieldNames(*agent)) known.push_back("agent." + n);
  return absl::InvalidArgumentError(absl::StrCat("unknown parameter '", key, "' for ", e.experiment,
                                                 "/", e.agent,
                                                 "; known: ", absl::StrJoin(known, ", ")));
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

absl::Status BadValue(const std::string& key, const std::string& value, const std::string& want) {
  return absl::InvalidArgumentError(
      absl::StrCat("bad value '", value, "' for parameter '", key, "': expected ", want));
}

}  // namespace

const std::vector<std::string>& KnownExperiments() {
  static const std::vector<std::string> names = {"hunting", "pendulum"};
  return names;
}

const std::vector<std::string>& KnownAgents(const std::string& experiment) {
  static const std::vector<std::string> hunting = {"flat-q", "cql", "mmrl"};
  static const std::vector<std::string> pendulum = {"mlqc", "actor-critic"};
  static const std::vector<std::string> none;
  return experiment == "hunting" ? hunting : experiment == "pendulum" ? pendulum : none;
}

absl::StatusOr<v1::RunSpec> NewRunSpec(const std::string& experiment, const std::string& agent) {
  absl::StatusOr<const Entry*> e = FindOrError(experiment, agent);
  if (!e.ok()) return e.status();
  v1::RunSpec spec;
  spec.set_experiment(experiment);
  spec.set_agent(agent);
  (*e)->init(&spec);
  return spec;
}

absl::Status ApplyOverride(v1::RunSpec* spec, const std::string& key, const std::string& value) {
  absl::StatusOr<const Entry*> e = FindOrError(spec->experiment(), spec->agent());
  if (!e.ok()) return e.status();
  auto located = Locate(**e, spec, key);
  if (!located.ok()) return located.status();
  auto [msg, field] = *located;
  const auto* refl = msg->GetReflection();
  const char* begin = value.c_str();
  char* end = nullptr;
  errno = 0;
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE: {
      const double v = std::strtod(begin, &end);
      if (value.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
        return BadValue(key, value, "a finite number");
      }
      refl->SetDouble(msg, field, v);
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_INT32: {
      const long long v = std::strtoll(begin, &end, 10);
      if (value.empty() || *end != '\0' || errno == ERANGE || v < INT_MIN || v > INT_MAX) {
        return BadValue(key, value, "an integer");
      }
      refl->SetInt32(msg, field, static_cast<int32_t>(v));
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_BOOL: {
      const std::string v = Lower(value);
      if (v != "true" && v != "false") return BadValue(key, value, "true or false");
      refl->SetBool(msg, field, v == "true");
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_ENUM: {
      const auto* type = field->enum_type();
      std::vector<std::string> names;
      for (int i = 0; i < type->value_count(); ++i) {
        names.push_back(Lower(type->value(i)->name()));
        if (names.back() == Lower(value)) {
          refl->SetEnum(msg, field, type->value(i));
          return absl::OkStatus();
        }
      }
      return BadValue(key, value, "one of " + absl::StrJoin(names, ", "));
    }
    default:
      return absl::InternalError(absl::StrCat("parameter '", key, "' has an unsupported type"));
  }
}

absl::StatusOr<std::string> ParameterText(const v1::RunSpec& spec, const std::string& key) {
  absl::StatusOr<const Entry*> e = FindOrError(spec.experiment(), spec.agent());
  if (!e.ok()) return e.status();
  v1::RunSpec copy = spec;
  auto located = Locate(**e, &copy, key);
  if (!located.ok()) return located.status();
  auto [msg, field] = *located;
  const auto* refl = msg->GetReflection();
  if (!refl->HasField(*msg, field)) return std::string("default");
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", refl->GetDouble(*msg, field));
      return std::string(buf);
    }
    case FieldDescriptor::CPPTYPE_INT32:
      return std::to_string(refl->GetInt32(*msg, field));
    case FieldDescriptor::CPPTYPE_BOOL:
      return std::string(refl->GetBool(*msg, field) ? "true" : "false");
    case FieldDescriptor::CPPTYPE_ENUM:
      return Lower(refl->GetEnum(*msg, field)->name());
    default:
      return absl::InternalError("unsupported parameter type");
  }
}

absl::Status Resolve(v1::RunSpec* spec) {
  absl::StatusOr<const Entry*> e = FindOrError(spec->experiment(), spec->agent());
  if (!e.ok()) return e.status();
  // The env and agent messages must be this pair's (a JSON config naming
  // another agent's message is an error, not something to ignore).
  v1::RunSpec probe;
  (*e)->init(&probe);
  if (spec->env_case() != v1::RunSpec::ENV_NOT_SET && spec->env_case() != probe.env_case()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the env configuration does not belong to experiment '", spec->experiment(), "'"));
  }
  if (spec->agent_config_case() != v1::RunSpec::AGENT_CONFIG_NOT_SET &&
      spec->agent_config_case() != probe.agent_config_case()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the agent configuration does not belong to agent '", spec->agent(), "'"));
  }
  (*e)->init(spec);
  if (spec->trials() < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("trials must be at least 1, got ", spec->trials()));
  }
  if (spec->seed() > static_cast<uint64_t>(INT64_MAX)) {
    return absl::InvalidArgumentError("seed must be below 2^63");
  }
  for (int t : spec->snapshot_trials()) {
    if (t < 1 || t > spec->trials()) {
      return absl::InvalidArgumentError(
          absl::StrCat("snapshot trial ", t, " is outside 1..", spec->trials()));
    }
  }
  for (int t : spec->trace_trials()) {
    if (t < 1 || t > spec->trials()) {
      return absl::InvalidArgumentError(
          absl::StrCat("trace trial ", t, " is outside 1..", spec->trials()));
    }
  }
  if (std::string err = (*e)->resolve(spec); !err.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(spec->experiment(), "/", spec->agent(), " configuration: ", err));
  }
  return absl::OkStatus();
}

std::string ToJson(const v1::RunSpec& spec) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_enums_as_ints = false;
  const auto status = google::protobuf::util::MessageToJsonString(spec, &out, options);
  MMRL_CHECK(status.ok(), status.ToString());
  return out;
}

absl::StatusOr<v1::RunSpec> FromJson(const std::string& json) {
  v1::RunSpec spec;
  google::protobuf::util::JsonParseOptions options;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &spec, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("bad run configuration JSON: ", status.message().as_string()));
  }
  return spec;
}

absl::StatusOr<std::unique_ptr<Run>> MakeRun(const v1::RunSpec& spec) {
  absl::StatusOr<const Entry*> e = FindOrError(spec.experiment(), spec.agent());
  if (!e.ok()) return e.status();
  v1::RunSpec resolved = spec;
  if (absl::Status s = Resolve(&resolved); !s.ok()) return s;
  return (*e)->make(resolved);
}

}  // namespace mmrl::runner
