#include "runner/registry.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/hunting/cql.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_run.h"
#include "core/hunting/mmrl_discrete.h"
#include "core/hunting/oracle_q.h"
#include "core/pendulum/actor_critic.h"
#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_run.h"
#include "core/util/check.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/util/json_util.h"
#include "runner/config.h"
#include "runner/json_depth.h"
#include "runner/options_codec.h"
#include "runner/recording.h"

namespace mmrl::runner {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

// One registered (experiment, agent): the RunSpec fields (members of the
// oneofs `env` and `agent_config`) that hold its configuration, and how to
// resolve and build it.
struct Entry {
  const char* experiment;
  const char* agent;
  const FieldDescriptor* env_field;    // e.g. RunSpec.hunting
  const FieldDescriptor* agent_field;  // e.g. RunSpec.flat_q
  // Fills unset fields with core defaults; returns "" or what is invalid.
  std::string (*resolve)(const Entry&, v1::RunSpec*);
  std::unique_ptr<Run> (*make)(const Entry&, const v1::RunSpec&);
};

const Message& EnvOf(const Entry& e, const v1::RunSpec& s) {
  return s.GetReflection()->GetMessage(s, e.env_field);
}
const Message& AgentOf(const Entry& e, const v1::RunSpec& s) {
  return s.GetReflection()->GetMessage(s, e.agent_field);
}
// These set the oneof to this pair's message (empty if it was unset).
Message* MutableEnvOf(const Entry& e, v1::RunSpec* s) {
  return s->GetReflection()->MutableMessage(s, e.env_field);
}
Message* MutableAgentOf(const Entry& e, v1::RunSpec* s) {
  return s->GetReflection()->MutableMessage(s, e.agent_field);
}

// The experiments: the name (also that of the RunSpec field holding the env
// configuration), the env Options, and the Run that couples the env to an agent.
struct Hunting {
  static constexpr const char* kName = "hunting";
  using EnvOptions = hunting::HuntingOptions;
  template <class Agent>
  static std::unique_ptr<Run> Make(const v1::RunSpec& s, const EnvOptions& env,
                                   const typename Agent::Options& agent) {
    return std::make_unique<hunting::HuntingRun<Agent>>(env, agent, s.seed());
  }
};

struct Pendulum {
  static constexpr const char* kName = "pendulum";
  using EnvOptions = pendulum::PendulumOptions;
  template <class Agent>
  static std::unique_ptr<Run> Make(const v1::RunSpec& s, const EnvOptions& env,
                                   const typename Agent::Options& agent) {
    return std::make_unique<pendulum::PendulumRun<Agent>>(
        env, agent, s.seed(), std::vector<int>(s.trace_trials().begin(), s.trace_trials().end()));
  }
};

// What a registered agent may customise beyond its parameter tables (most
// need nothing): the values its unset fields take, the env defaults it
// implies, and the fields of its message that are not parameters.
template <class EnvOptions, class AgentOptions>
struct NoPreset {
  static EnvOptions EnvBase(const v1::RunSpec&) { return EnvOptions{}; }
  static AgentOptions AgentBase(const v1::RunSpec&) { return AgentOptions{}; }
  static std::vector<std::string> NotParameters() { return {}; }
  static void AfterResolve(v1::RunSpec*) {}
  // What the env and agent options, each valid alone, cannot be together ("" if fine).
  static std::string CheckPair(const EnvOptions&, const AgentOptions&) { return ""; }
};

// MlqcConfig.preset picks the base Options (b1, b2, b0, paper) before the set
// fields override it; the presets also choose the task's control cost R when
// PendulumConfig.control_cost is unset (b1, b2, b0: 0.05; paper: 0.1; SPEC 5.8).
// The resolved form keeps the preset as given (b1 if unset).
struct MlqcPreset : NoPreset<pendulum::PendulumOptions, pendulum::MlqcOptions> {
  static pendulum::PendulumOptions EnvBase(const v1::RunSpec& s) {
    pendulum::PendulumOptions o;
    o.R = s.mlqc().preset() == v1::MlqcConfig::PAPER ? 0.1 : 0.05;
    return o;
  }
  static pendulum::MlqcOptions AgentBase(const v1::RunSpec& s) {
    switch (s.mlqc().preset()) {
      case v1::MlqcConfig::B0:
        return pendulum::B0Options();
      case v1::MlqcConfig::PAPER:
        return pendulum::PaperOptions();
      case v1::MlqcConfig::B2:
        return pendulum::B2Options();
      default:
        return pendulum::B1Options();
    }
  }
  static std::vector<std::string> NotParameters() { return {"preset"}; }
  static void AfterResolve(v1::RunSpec* s) { s->mutable_mlqc()->set_preset(s->mlqc().preset()); }
};

// The oracle baselines of core/pendulum/mlqc.h (issue 13): MLQC with its
// responsibility from the true condition ("mlqc-oracle") or with exact,
// unlearned models ("mlqc-exact"); the MlqcConfig message and presets of
// "mlqc", the agent's name sets the oracle.
template <bool pendulum::MlqcOptions::*kFlag>
struct MlqcOraclePreset : MlqcPreset {
  static pendulum::MlqcOptions AgentBase(const v1::RunSpec& s) {
    pendulum::MlqcOptions o = MlqcPreset::AgentBase(s);
    o.*kFlag = true;
    return o;
  }
  static std::string CheckPair(const pendulum::PendulumOptions& env,
                               const pendulum::MlqcOptions& agent) {
    const int conditions = pendulum::TaskInfoOf(env).num_conditions;
    if (agent.oracle_condition && agent.modules < conditions) {
      return absl::StrCat("agent: modules must be at least ", conditions,
                          " (one per condition of the switch schedule) for mlqc-oracle");
    }
    return "";
  }
};

template <class Experiment, class Agent, class Preset>
std::string ResolveEntry(const Entry& e, v1::RunSpec* spec) {
  const auto env = FromProto(EnvOf(e, *spec), Preset::EnvBase(*spec));
  const auto agent = FromProto(AgentOf(e, *spec), Preset::AgentBase(*spec));
  if (std::string err = env.Validate(); !err.empty()) return "env: " + err;
  if (std::string err = agent.Validate(); !err.empty()) return "agent: " + err;
  if (std::string err = Preset::CheckPair(env, agent); !err.empty()) return err;
  ToProto(env, MutableEnvOf(e, spec));
  ToProto(agent, MutableAgentOf(e, spec));
  Preset::AfterResolve(spec);
  return "";
}

template <class Experiment, class Agent, class Preset>
std::unique_ptr<Run> MakeEntry(const Entry& e, const v1::RunSpec& spec) {
  return Experiment::template Make<Agent>(spec, FromProto(EnvOf(e, spec), Preset::EnvBase(spec)),
                                          FromProto(AgentOf(e, spec), Preset::AgentBase(spec)));
}

// An entry for Agent in Experiment, its configuration in RunSpec field
// `config_field`. Checks (always, once) that the parameter tables of the env
// and agent Options match their messages field for field.
template <class Experiment, class Agent,
          class Preset = NoPreset<typename Experiment::EnvOptions, typename Agent::Options>>
Entry Register(const char* agent, const char* config_field) {
  const auto* d = v1::RunSpec::descriptor();
  const Entry e{Experiment::kName,
                agent,
                d->FindFieldByName(Experiment::kName),
                d->FindFieldByName(config_field),
                &ResolveEntry<Experiment, Agent, Preset>,
                &MakeEntry<Experiment, Agent, Preset>};
  MMRL_CHECK(e.env_field != nullptr && e.env_field->containing_oneof() == d->FindOneofByName("env"),
             absl::StrCat("RunSpec has no env message '", Experiment::kName, "'"));
  MMRL_CHECK(e.agent_field != nullptr &&
                 e.agent_field->containing_oneof() == d->FindOneofByName("agent_config"),
             absl::StrCat("RunSpec has no agent_config message '", config_field, "'"));
  const std::string err =
      CheckParamTable<typename Experiment::EnvOptions>(e.env_field->message_type()) +
      CheckParamTable<typename Agent::Options>(e.agent_field->message_type(),
                                               Preset::NotParameters());
  MMRL_CHECK(err.empty(), absl::StrCat(Experiment::kName, "/", agent, ": ", err));
  return e;
}

// The registry: one line per (experiment, agent).
const std::vector<Entry>& Entries() {
  static const std::vector<Entry> entries = {
      Register<Hunting, hunting::FlatQAgent>("flat-q", "flat_q"),
      Register<Hunting, hunting::CqlAgent>("cql", "cql"),
      Register<Hunting, hunting::MmrlAgent>("mmrl", "mmrl"),
      Register<Hunting, hunting::OracleQAgent>("oracle-q", "oracle_q"),
      Register<Pendulum, pendulum::MlqcAgent, MlqcPreset>("mlqc", "mlqc"),
      Register<Pendulum, pendulum::MlqcAgent,
               MlqcOraclePreset<&pendulum::MlqcOptions::oracle_condition>>("mlqc-oracle", "mlqc"),
      Register<Pendulum, pendulum::MlqcAgent,
               MlqcOraclePreset<&pendulum::MlqcOptions::exact_models>>("mlqc-exact", "mlqc"),
      Register<Pendulum, pendulum::ActorCriticAgent>("actor-critic", "actor_critic"),
  };
  return entries;
}

const Entry* Find(const std::string& experiment, const std::string& agent) {
  for (const Entry& e : Entries()) {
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
  Message* env = MutableEnvOf(e, spec);
  Message* agent = MutableAgentOf(e, spec);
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
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const Entry& e : Entries()) {
      if (std::find(out.begin(), out.end(), e.experiment) == out.end()) out.push_back(e.experiment);
    }
    return out;
  }();
  return names;
}

const std::vector<std::string>& KnownAgents(const std::string& experiment) {
  static const std::map<std::string, std::vector<std::string>> agents = [] {
    std::map<std::string, std::vector<std::string>> out;
    for (const Entry& e : Entries()) out[e.experiment].push_back(e.agent);
    return out;
  }();
  static const std::vector<std::string> none;
  const auto it = agents.find(experiment);
  return it == agents.end() ? none : it->second;
}

absl::StatusOr<v1::RunSpec> NewRunSpec(const std::string& experiment, const std::string& agent) {
  absl::StatusOr<const Entry*> e = FindOrError(experiment, agent);
  if (!e.ok()) return e.status();
  v1::RunSpec spec;
  spec.set_experiment(experiment);
  spec.set_agent(agent);
  MutableEnvOf(**e, &spec);
  MutableAgentOf(**e, &spec);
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
  const auto* refl = spec->GetReflection();
  const FieldDescriptor* env_set =
      refl->GetOneofFieldDescriptor(*spec, (*e)->env_field->containing_oneof());
  if (env_set != nullptr && env_set != (*e)->env_field) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the env configuration does not belong to experiment '", spec->experiment(), "'"));
  }
  const FieldDescriptor* agent_set =
      refl->GetOneofFieldDescriptor(*spec, (*e)->agent_field->containing_oneof());
  if (agent_set != nullptr && agent_set != (*e)->agent_field) {
    return absl::InvalidArgumentError(
        absl::StrCat("the agent configuration does not belong to agent '", spec->agent(), "'"));
  }
  MutableEnvOf(**e, spec);
  MutableAgentOf(**e, spec);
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
  if (absl::Status s = ValidateRecording(spec->recording(), "recording"); !s.ok()) return s;
  if (!KeepsTrialRows(spec->recording()) && !spec->trace_trials().empty()) {
    return absl::InvalidArgumentError(
        "trace_trials: a run recorded as epochs (recording.trials EPOCHS) keeps no per-trial row; "
        "record its trials ALL to trace them");
  }
  for (int t : spec->trace_trials()) {
    if (t < 1 || t > spec->trials()) {
      return absl::InvalidArgumentError(
          absl::StrCat("trace trial ", t, " is outside 1..", spec->trials()));
    }
  }
  if (std::string err = (*e)->resolve(**e, spec); !err.empty()) {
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
  if (absl::Status s = CheckJsonDepth(json); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("bad run configuration JSON: ", s.message()));
  }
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
  return (*e)->make(**e, resolved);
}

}  // namespace mmrl::runner
