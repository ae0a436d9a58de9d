#include "runner/config.h"

#include <gtest/gtest.h>

#include <type_traits>

#include "core/hunting/cql.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_discrete.h"
#include "core/pendulum/actor_critic.h"
#include "core/pendulum/mlqc.h"
#include "core/pendulum/pendulum_env.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/util/message_differencer.h"
#include "runner/options_codec.h"
#include "runner/registry.h"

namespace mmrl::runner {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

// Sets every field of m to a value that differs from the core defaults.
void FillDistinct(Message* m) {
  const auto* d = m->GetDescriptor();
  const auto* r = m->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_DOUBLE:
        r->SetDouble(m, f, 0.123 + i);
        break;
      case FieldDescriptor::CPPTYPE_INT32:
        r->SetInt32(m, f, 7 + i);
        break;
      case FieldDescriptor::CPPTYPE_BOOL:
        r->SetBool(m, f, i % 2 == 0);
        break;
      case FieldDescriptor::CPPTYPE_ENUM:
        r->SetEnum(m, f, f->enum_type()->value(f->enum_type()->value_count() - 1));
        break;
      default:
        FAIL() << "field type not covered: " << f->full_name();
    }
  }
}

template <class Options, class Config>
void ExpectRoundTrip() {
  Config in;
  FillDistinct(&in);
  Config out;
  ToProto(FromProto<Options>(in), &out);
  if constexpr (std::is_same_v<Config, v1::MlqcConfig>) {
    EXPECT_FALSE(out.has_preset());  // the preset is not a parameter: the registry keeps it
    out.set_preset(in.preset());
  }
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(in, out))
      << "a field is lost between proto and core: " << in.DebugString() << " vs "
      << out.DebugString();
}

TEST(ConfigTest, EveryFieldSurvivesProtoCoreRoundTrip) {
  ExpectRoundTrip<hunting::HuntingOptions, v1::HuntingConfig>();
  ExpectRoundTrip<hunting::FlatQOptions, v1::FlatQConfig>();
  ExpectRoundTrip<hunting::CqlOptions, v1::CqlConfig>();
  ExpectRoundTrip<hunting::MmrlOptions, v1::MmrlConfig>();
  ExpectRoundTrip<pendulum::PendulumOptions, v1::PendulumConfig>();
  ExpectRoundTrip<pendulum::MlqcOptions, v1::MlqcConfig>();
  ExpectRoundTrip<pendulum::ActorCriticOptions, v1::ActorCriticConfig>();
}

// Every enum value, each way, by name.
TEST(ConfigTest, EnumsConvertByName) {
  v1::HuntingConfig h;
  h.set_catch_rule(v1::HuntingConfig::HUNTER_FIRST_ANY);
  EXPECT_EQ(FromProto<hunting::HuntingOptions>(h).catch_rule, hunting::CatchRule::kHunterFirstAny);
  for (const auto& e : hunting::kCatchRuleNames) {
    hunting::HuntingOptions o;
    o.catch_rule = e.value;
    ToProto(o, &h);
    EXPECT_EQ(v1::HuntingConfig::CatchRule_Name(h.catch_rule()), e.name);
  }
  v1::MlqcConfig m;
  for (const auto& e : pendulum::kLearningRuleNames) {
    pendulum::MlqcOptions o;
    o.dyn_rule = e.value;
    ToProto(o, &m);
    EXPECT_EQ(v1::LearningRule_Name(m.dyn_rule()), e.name);
    EXPECT_EQ(FromProto<pendulum::MlqcOptions>(m).dyn_rule, e.value);
  }
}

// A parameter table that disagrees with its message is reported field by field.
struct PartialFlatQ {
  double gamma = 0.9;
  int beta = 1;       // the proto field is a double
  double zeta = 0.1;  // no such field
  static constexpr auto Params() {
    return std::tuple{Param("gamma", &PartialFlatQ::gamma), Param("beta", &PartialFlatQ::beta),
                      Param("zeta", &PartialFlatQ::zeta)};
  }
};

TEST(ConfigTest, CheckParamTableNamesEveryDisagreement) {
  EXPECT_EQ(CheckParamTable<hunting::FlatQOptions>(v1::FlatQConfig::descriptor()), "");
  EXPECT_EQ(CheckParamTable<pendulum::MlqcOptions>(v1::MlqcConfig::descriptor(), {"preset"}), "");
  EXPECT_NE(CheckParamTable<pendulum::MlqcOptions>(v1::MlqcConfig::descriptor())
                .find("mmrl.v1.MlqcConfig.preset is not in the parameter table"),
            std::string::npos);
  const std::string err = CheckParamTable<PartialFlatQ>(v1::FlatQConfig::descriptor());
  EXPECT_NE(err.find("mmrl.v1.FlatQConfig.beta is a double, not an optional field"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("parameter 'zeta' has no field"), std::string::npos) << err;
  EXPECT_NE(err.find("mmrl.v1.FlatQConfig.eta is not in the parameter table"), std::string::npos)
      << err;
  EXPECT_EQ(CheckParamTable<hunting::HuntingOptions>(v1::HuntingConfig::descriptor()), "");
}

// The oracle baselines share MlqcConfig and its presets; the agent's name
// sets the oracle, and mlqc-oracle needs a module per condition.
TEST(ConfigTest, PendulumOraclesResolve) {
  for (const char* agent : {"mlqc-oracle", "mlqc-exact"}) {
    auto spec = NewRunSpec("pendulum", agent);
    ASSERT_TRUE(spec.ok()) << spec.status();
    spec->set_trials(3);
    ASSERT_TRUE(ApplyOverride(&*spec, "preset", "b2").ok());
    ASSERT_TRUE(Resolve(&*spec).ok()) << agent;
    EXPECT_EQ(spec->agent(), agent);
    EXPECT_EQ(spec->mlqc().preset(), v1::MlqcConfig::B2);
    EXPECT_EQ(spec->mlqc().tau_p(), 0.05);
    EXPECT_TRUE(MakeRun(*spec).ok()) << agent;
  }
  auto one = NewRunSpec("pendulum", "mlqc-oracle");
  one->set_trials(3);
  ASSERT_TRUE(ApplyOverride(&*one, "modules", "1").ok());
  ASSERT_TRUE(Resolve(&*one).ok());  // one condition: one module serves it
  ASSERT_TRUE(ApplyOverride(&*one, "switch_trial", "50").ok());
  const absl::Status two = Resolve(&*one);
  EXPECT_EQ(two.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(two.message().find("modules must be at least 2"), std::string::npos) << two;
}

TEST(ConfigTest, PendulumPresetsResolve) {
  auto spec = NewRunSpec("pendulum", "mlqc");
  ASSERT_TRUE(spec.ok()) << spec.status();
  spec->set_trials(3);
  ASSERT_TRUE(Resolve(&*spec).ok());
  EXPECT_EQ(spec->mlqc().preset(), v1::MlqcConfig::B1);
  EXPECT_EQ(spec->mlqc().modules(), 2);
  EXPECT_EQ(spec->mlqc().init_m_theta(), 0.25);
  EXPECT_EQ(spec->pendulum().control_cost(), 0.05);
  auto paper = NewRunSpec("pendulum", "mlqc");
  paper->set_trials(3);
  ASSERT_TRUE(ApplyOverride(&*paper, "preset", "paper").ok());
  ASSERT_TRUE(ApplyOverride(&*paper, "modules", "4").ok());
  ASSERT_TRUE(Resolve(&*paper).ok());
  EXPECT_EQ(paper->mlqc().preset(), v1::MlqcConfig::PAPER);
  EXPECT_EQ(paper->mlqc().dyn_rule(), v1::RLS_FORGET);
  EXPECT_EQ(paper->mlqc().tau(), 1.0);
  EXPECT_EQ(paper->mlqc().modules(), 4);  // the user's override beats the preset
  EXPECT_EQ(paper->pendulum().control_cost(), 0.1);
  auto b2 = NewRunSpec("pendulum", "mlqc");
  b2->set_trials(3);
  ASSERT_TRUE(ApplyOverride(&*b2, "preset", "b2").ok());
  ASSERT_TRUE(Resolve(&*b2).ok());
  EXPECT_EQ(b2->mlqc().preset(), v1::MlqcConfig::B2);
  EXPECT_EQ(b2->mlqc().dyn_rule(), v1::RLS_FORGET);
  EXPECT_EQ(b2->mlqc().tau_p(), 0.05);
  EXPECT_EQ(b2->mlqc().init_m_theta(), 0.25);
  EXPECT_EQ(b2->pendulum().control_cost(), 0.05);
  // Resolving again is a no-op (the resolved form is a fixed point).
  v1::RunSpec again = *paper;
  ASSERT_TRUE(Resolve(&again).ok());
  EXPECT_EQ(ToJson(again), ToJson(*paper));
  auto ac = NewRunSpec("pendulum", "actor-critic");
  ac->set_trials(2);
  ASSERT_TRUE(Resolve(&*ac).ok());
  EXPECT_EQ(ac->actor_critic().grid_theta(), 15);
  ac->add_trace_trials(3);
  EXPECT_FALSE(Resolve(&*ac).ok());
}

TEST(ConfigTest, ResolveSetsEveryFieldToTheSpecDefaults) {
  for (const std::string agent : {"flat-q", "cql", "mmrl"}) {
    auto spec = NewRunSpec("hunting", agent);
    ASSERT_TRUE(spec.ok()) << spec.status();
    spec->set_trials(10);
    ASSERT_TRUE(Resolve(&*spec).ok());
    for (const Message* m : {static_cast<const Message*>(&spec->hunting()),
                             agent == "flat-q" ? static_cast<const Message*>(&spec->flat_q())
                             : agent == "cql"  ? static_cast<const Message*>(&spec->cql())
                                               : static_cast<const Message*>(&spec->mmrl())}) {
      for (int i = 0; i < m->GetDescriptor()->field_count(); ++i) {
        EXPECT_TRUE(m->GetReflection()->HasField(*m, m->GetDescriptor()->field(i)))
            << agent << ": " << m->GetDescriptor()->field(i)->full_name() << " unresolved";
      }
    }
  }
  auto spec = NewRunSpec("hunting", "mmrl");
  spec->set_trials(1);
  ASSERT_TRUE(Resolve(&*spec).ok());
  // SPEC 1 and 2.3.
  EXPECT_EQ(spec->hunting().catch_rule(), v1::HuntingConfig::SIMULTANEOUS);
  EXPECT_EQ(spec->hunting().start_rule(), v1::HuntingConfig::EXCLUDE_HUNTER);
  EXPECT_EQ(spec->hunting().max_steps(), 100);
  EXPECT_EQ(spec->hunting().catch_reward(), 10);
  EXPECT_EQ(spec->hunting().step_reward(), -1);
  EXPECT_EQ(spec->mmrl().modules(), 4);
  EXPECT_EQ(spec->mmrl().gamma(), 0.9);
  EXPECT_EQ(spec->mmrl().beta(), 1.0);
  EXPECT_EQ(spec->mmrl().alpha(), 0.8);
  EXPECT_EQ(spec->mmrl().eta_f(), 0.2);
  auto cql = NewRunSpec("hunting", "cql");
  cql->set_trials(1);
  ASSERT_TRUE(Resolve(&*cql).ok());
  EXPECT_EQ(cql->cql().alpha(), 0.99);  // appendix: "alpha = 0.99"
  EXPECT_EQ(cql->cql().sigma(), 1.0);
}

TEST(ConfigTest, OverridesParseByFieldType) {
  auto spec = NewRunSpec("hunting", "mmrl");
  ASSERT_TRUE(ApplyOverride(&*spec, "eta_f", "0.05").ok());
  ASSERT_TRUE(ApplyOverride(&*spec, "agent.modules", "6").ok());
  ASSERT_TRUE(ApplyOverride(&*spec, "env.catch_rule", "hunter_first").ok());
  ASSERT_TRUE(ApplyOverride(&*spec, "start_rule", "ANY_CELL").ok());
  EXPECT_EQ(spec->mmrl().eta_f(), 0.05);
  EXPECT_EQ(spec->mmrl().modules(), 6);
  EXPECT_EQ(spec->hunting().catch_rule(), v1::HuntingConfig::HUNTER_FIRST);
  EXPECT_EQ(spec->hunting().start_rule(), v1::HuntingConfig::ANY_CELL);
  EXPECT_EQ(*ParameterText(*spec, "catch_rule"), "hunter_first");
  EXPECT_EQ(*ParameterText(*spec, "eta_f"), "0.050000000000000003");
}

TEST(ConfigTest, BadOverridesAreRejectedAndChangeNothing) {
  auto spec = NewRunSpec("hunting", "mmrl");
  const v1::RunSpec before = *spec;
  struct Case {
    std::string key, value, message;
  } cases[] = {
      {"eta_q", "0.1", "unknown parameter 'eta_q'"},
      {"env.eta_f", "0.1", "unknown parameter 'env.eta_f'"},
      {"eta_f", "fast", "expected a finite number"},
      {"eta_f", "0.1x", "expected a finite number"},
      {"eta_f", "nan", "expected a finite number"},
      {"modules", "2.5", "expected an integer"},
      {"modules", "99999999999", "expected an integer"},
      {"catch_rule", "diagonal", "one of simultaneous, hunter_first, hunter_first_any"},
  };
  for (const Case& c : cases) {
    const absl::Status s = ApplyOverride(&*spec, c.key, c.value);
    EXPECT_TRUE(absl::IsInvalidArgument(s)) << c.key << "=" << c.value;
    EXPECT_NE(s.message().find(c.message), std::string::npos) << s.message();
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(before, *spec));
  }
  // The unknown-key message lists what is known.
  const absl::Status s = ApplyOverride(&*spec, "eta_q", "1");
  EXPECT_NE(s.message().find("agent.eta_f"), std::string::npos) << s.message();
}

TEST(ConfigTest, ResolveRejectsInvalidConfigurations) {
  struct Case {
    std::string agent, key, value, message;
  } cases[] = {
      {"mmrl", "eta_f", "0", "eta_f must be in (0, 1]"},
      {"mmrl", "modules", "0", "modules must be in"},
      {"cql", "sigma", "-1", "sigma must be in"},
      {"flat-q", "gamma", "1", "gamma must be in [0, 1)"},
      {"flat-q", "max_steps", "0", "max_steps must be in"},
  };
  for (const Case& c : cases) {
    auto spec = NewRunSpec("hunting", c.agent);
    spec->set_trials(10);
    ASSERT_TRUE(ApplyOverride(&*spec, c.key, c.value).ok());
    const absl::Status s = Resolve(&*spec);
    EXPECT_TRUE(absl::IsInvalidArgument(s)) << c.key;
    EXPECT_NE(s.message().find(c.message), std::string::npos) << s.message();
  }
  auto spec = NewRunSpec("hunting", "mmrl");
  spec->set_trials(0);
  EXPECT_TRUE(absl::IsInvalidArgument(Resolve(&*spec)));
  spec->set_trials(10);
  spec->add_snapshot_trials(11);
  EXPECT_TRUE(absl::IsInvalidArgument(Resolve(&*spec)));
  // An agent message that is not this agent's.
  auto mixed = NewRunSpec("hunting", "mmrl");
  mixed->set_trials(10);
  mixed->mutable_cql();
  EXPECT_TRUE(absl::IsInvalidArgument(Resolve(&*mixed)));
}

TEST(ConfigTest, UnknownExperimentOrAgentListsKnownOnes) {
  auto bad_agent = NewRunSpec("hunting", "dqn");
  ASSERT_TRUE(absl::IsInvalidArgument(bad_agent.status()));
  EXPECT_NE(bad_agent.status().message().find("flat-q, cql, mmrl"), std::string::npos);
  auto bad_experiment = NewRunSpec("maze", "mmrl");
  ASSERT_TRUE(absl::IsInvalidArgument(bad_experiment.status()));
  EXPECT_NE(bad_experiment.status().message().find("known: hunting"), std::string::npos);
}

TEST(ConfigTest, JsonRoundTripOfAResolvedSpec) {
  auto spec = NewRunSpec("hunting", "cql");
  spec->set_trials(123);
  spec->set_seed(9223372036854775807ULL);
  ASSERT_TRUE(ApplyOverride(&*spec, "sigma", "0.3").ok());
  ASSERT_TRUE(Resolve(&*spec).ok());
  const std::string json = ToJson(*spec);
  auto back = FromJson(json);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(*spec, *back)) << json;
  EXPECT_FALSE(FromJson("{\"trails\": 3}").ok());
}

}  // namespace
}  // namespace mmrl::runner
