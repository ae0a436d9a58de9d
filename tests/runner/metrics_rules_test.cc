// runner::MetricsRules (runner/metrics_rules.h): every honest run of every
// registered agent passes its own rules (found through the registry, so a new
// agent is covered when it is registered), and each rule refuses what breaks
// it, naming the trial and the field.
#include "runner/metrics_rules.h"

#include <cmath>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "runner/config.h"
#include "runner/execute.h"
#include "runner/registry.h"

namespace mmrl::runner {
namespace {

struct Pair {
  std::string experiment, agent;
  int modules = 0;  // 0: the agent's default (or none)
};
void PrintTo(const Pair& p, std::ostream* os) {
  *os << p.experiment << "/" << p.agent << "/modules=" << p.modules;
}

std::vector<Pair> Cases() {
  std::vector<Pair> out;
  for (const std::string& e : KnownExperiments()) {
    for (const std::string& a : KnownAgents(e)) {
      out.push_back({e, a, 0});
      // Another module count where the agent has one.
      v1::RunSpec spec = *NewRunSpec(e, a);
      if (ApplyOverride(&spec, "agent.modules", "3").ok()) out.push_back({e, a, 3});
    }
  }
  return out;
}

// A short run of `p` that snapshots and traces: 40 hunting trials, or 3
// pendulum trials of 2 s.
v1::RunSpec ShortSpec(const Pair& p) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec(p.experiment, p.agent);
  EXPECT_TRUE(spec.ok()) << spec.status();
  const bool hunting = p.experiment == "hunting";
  spec->set_trials(hunting ? 40 : 3);
  spec->set_seed(7);
  spec->add_snapshot_trials(1);
  spec->add_trace_trials(2);
  if (p.modules > 0) {
    EXPECT_TRUE(ApplyOverride(&*spec, "agent.modules", "3").ok());
  }
  if (!hunting) {
    EXPECT_TRUE(ApplyOverride(&*spec, "env.trial_time", "2").ok());
  }
  const absl::Status s = Resolve(&*spec);
  EXPECT_TRUE(s.ok()) << s;
  return *spec;
}

class HonestRunsTest : public ::testing::TestWithParam<Pair> {};

TEST_P(HonestRunsTest, EveryTrialAndSnapshotPassesTheRunsRules) {
  const v1::RunSpec spec = ShortSpec(GetParam());
  absl::StatusOr<MetricsRules> rules = MetricsRulesOf(spec);
  ASSERT_TRUE(rules.ok()) << rules.status();
  absl::StatusOr<RunResult> result = ExecuteRun(spec);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(static_cast<int>(result->trials.size()), spec.trials());
  for (const TrialMetrics& t : result->trials) {
    const absl::Status s = CheckTrial(*rules, t);
    EXPECT_TRUE(s.ok()) << s;
  }
  ASSERT_FALSE(result->snapshots.empty());
  for (const ModuleSnapshot& snap : result->snapshots) {
    const absl::Status s = CheckSnapshot(*rules, snap);
    EXPECT_TRUE(s.ok()) << s;
  }
  // The rules say what the run does, not more: the declared module vectors
  // and the traced trial are there.
  const TrialMetrics& traced = result->trials[1];
  EXPECT_EQ(static_cast<int>(traced.responsibility.size()), rules->shape.responsibility_size);
  EXPECT_EQ(static_cast<int>(traced.likelihood.size()), rules->shape.likelihood_size);
  EXPECT_EQ(traced.trace_columns.empty(), rules->shape.trace_columns.empty());
}

INSTANTIATE_TEST_SUITE_P(Registry, HonestRunsTest, ::testing::ValuesIn(Cases()));

// MMRL keeps each F row as a scale times a vector (core/hunting/mmrl_discrete.h),
// whose product may round one ulp above 1: seed 8 of 3000 trials reached
// 1 + 2^-52 at trial 1636, which the coordinator refused, so the farm dropped
// the run. Its reported likelihoods stay probabilities.
TEST(HonestLongRunTest, MmrlsLikelihoodsStayProbabilitiesOverALongRun) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec("hunting", "mmrl");
  ASSERT_TRUE(spec.ok()) << spec.status();
  spec->set_trials(3000);
  spec->set_seed(8);
  ASSERT_TRUE(Resolve(&*spec).ok());
  absl::StatusOr<MetricsRules> rules = MetricsRulesOf(*spec);
  ASSERT_TRUE(rules.ok()) << rules.status();
  absl::StatusOr<RunResult> result = ExecuteRun(*spec);
  ASSERT_TRUE(result.ok()) << result.status();
  int refused = 0;
  for (const TrialMetrics& t : result->trials) {
    if (const absl::Status s = CheckTrial(*rules, t); !s.ok() && ++refused == 1) {
      ADD_FAILURE() << s;
    }
  }
  EXPECT_EQ(refused, 0);
}

// One honest trial of `spec` and its rules, to break one field at a time.
struct Sample {
  MetricsRules rules;
  TrialMetrics trial;   // a non-traced trial
  TrialMetrics traced;  // trial 2, traced where the run traces
  ModuleSnapshot snapshot;
};
Sample SampleOf(const Pair& p) {
  const v1::RunSpec spec = ShortSpec(p);
  Sample s{*MetricsRulesOf(spec), {}, {}, {}};
  RunResult r = *ExecuteRun(spec);
  s.trial = r.trials[0];
  s.traced = r.trials[1];
  s.snapshot = r.snapshots.at(0);
  return s;
}

// `status` is INVALID_ARGUMENT and its message holds every one of `words`.
void ExpectRefused(const absl::Status& status, const std::vector<std::string>& words) {
  EXPECT_TRUE(absl::IsInvalidArgument(status)) << status;
  for (const std::string& w : words) {
    EXPECT_NE(status.message().find(w), std::string::npos) << status << " lacks '" << w << "'";
  }
}

TEST(MetricsRulesTest, HuntingTrialFieldsOutOfRangeAreRefused) {
  const Sample s = SampleOf({"hunting", "mmrl", 0});
  ASSERT_TRUE(CheckTrial(s.rules, s.trial).ok());
  TrialMetrics t = s.trial;
  t.steps = -7;
  ExpectRefused(CheckTrial(s.rules, t), {"trial 1", "steps -7", "[0, 100]"});
  t = s.trial;
  t.steps = 101;
  ExpectRefused(CheckTrial(s.rules, t), {"steps 101"});
  t = s.trial;
  t.condition = 123456;
  ExpectRefused(CheckTrial(s.rules, t), {"condition 123456", "[0, 4)"});
  t.condition = -1;
  ExpectRefused(CheckTrial(s.rules, t), {"condition -1"});
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    t = s.trial;
    t.reward = bad;
    ExpectRefused(CheckTrial(s.rules, t), {"reward"});
  }
  t = s.trial;
  t.trial = 41;
  ExpectRefused(CheckTrial(s.rules, t), {"trial 41", "1..40"});
  t.trial = 0;
  ExpectRefused(CheckTrial(s.rules, t), {"trial 0"});
  // Module vectors: the agent's count, values in [0, 1].
  t = s.trial;
  t.responsibility.push_back(0.0);
  ExpectRefused(CheckTrial(s.rules, t), {"responsibility", "modules"});
  t = s.trial;
  t.likelihood.pop_back();
  ExpectRefused(CheckTrial(s.rules, t), {"likelihood"});
  t = s.trial;
  t.responsibility[0] = 1.5;
  ExpectRefused(CheckTrial(s.rules, t), {"responsibility[0] = 1.5"});
  t = s.trial;
  t.likelihood[0] = std::numeric_limits<double>::quiet_NaN();
  ExpectRefused(CheckTrial(s.rules, t), {"likelihood[0]"});
  // Hunting never traces.
  t = s.trial;
  t.trace_columns = {"t"};
  t.trace.assign(static_cast<size_t>(t.steps), 0.0);
  ExpectRefused(CheckTrial(s.rules, t), {"trace"});
}

TEST(MetricsRulesTest, ModuleRowsForAFlatQRunAreRefused) {
  const Sample s = SampleOf({"hunting", "flat-q", 0});
  ASSERT_TRUE(CheckTrial(s.rules, s.trial).ok());
  EXPECT_EQ(s.rules.num_modules, 0);
  TrialMetrics t = s.trial;
  t.responsibility = {1.0};
  ExpectRefused(CheckTrial(s.rules, t), {"trial 1", "responsibility", "not modular"});
  t = s.trial;
  t.likelihood = {0.5};
  ExpectRefused(CheckTrial(s.rules, t), {"likelihood", "not modular"});
  t = s.trial;
  static const char* kName = "a21";
  t.module_scalars = {{{kName, 1.0}}};
  ExpectRefused(CheckTrial(s.rules, t), {"module scalars for 1 modules"});
}

TEST(MetricsRulesTest, PendulumTrialsHaveTheirStepsNoTerminalNoLikelihoodAndTheirTrace) {
  const Sample s = SampleOf({"pendulum", "mlqc", 3});
  ASSERT_TRUE(CheckTrial(s.rules, s.trial).ok());
  ASSERT_TRUE(CheckTrial(s.rules, s.traced).ok());
  ASSERT_FALSE(s.traced.trace.empty());
  TrialMetrics t = s.trial;
  t.steps -= 1;  // every pendulum trial runs trial_time / dt steps
  ExpectRefused(CheckTrial(s.rules, t), {"steps 199", "[200, 200]"});
  t = s.trial;
  t.terminated = true;
  ExpectRefused(CheckTrial(s.rules, t), {"terminated"});
  t = s.trial;
  t.condition = 2;
  ExpectRefused(CheckTrial(s.rules, t), {"condition 2", "[0, 2)"});
  t = s.trial;
  t.likelihood.assign(3, 0.5);
  ExpectRefused(CheckTrial(s.rules, t), {"likelihood has 3 values"});
  t = s.trial;
  t.module_scalars.pop_back();
  ExpectRefused(CheckTrial(s.rules, t), {"module scalars for 2 modules", "has 3"});
  // A trace only on a traced trial, with the run's columns and `steps` rows.
  t = s.trial;
  t.trace_columns = s.traced.trace_columns;
  t.trace = s.traced.trace;
  ExpectRefused(CheckTrial(s.rules, t), {"trial 1", "trace_trials"});
  t = s.traced;
  t.trace.pop_back();
  ExpectRefused(CheckTrial(s.rules, t), {"trial 2", "trace of"});
  t = s.traced;
  t.trace_columns.pop_back();
  ExpectRefused(CheckTrial(s.rules, t), {"trace columns"});
  t = s.traced;
  t.trace_columns[0] = "time";
  ExpectRefused(CheckTrial(s.rules, t), {"trace columns"});
  // Named scalars are not range-checked (learned quantities).
  t = s.trial;
  ASSERT_FALSE(t.scalars.empty());
  t.scalars[0].value = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(CheckTrial(s.rules, t).ok());
}

TEST(MetricsRulesTest, SnapshotsOnlyOfTheRunsTrialsModulesAndKinds) {
  const Sample s = SampleOf({"hunting", "cql", 3});
  ASSERT_TRUE(CheckSnapshot(s.rules, s.snapshot).ok());
  ModuleSnapshot snap = s.snapshot;
  snap.trial = 2;  // snapshots are taken after trial 1 (asked) and 40 (the last)
  ExpectRefused(CheckSnapshot(s.rules, snap), {"trial 2", "snapshot_trials"});
  snap.trial = 40;
  EXPECT_TRUE(CheckSnapshot(s.rules, snap).ok());
  snap = s.snapshot;
  snap.module = 3;
  ExpectRefused(CheckSnapshot(s.rules, snap), {"module 3", "3 modules"});
  snap.module = -1;
  ExpectRefused(CheckSnapshot(s.rules, snap), {"module -1"});
  snap = s.snapshot;
  snap.kind = "prediction";  // MMRL's, not CQ-L's
  ExpectRefused(CheckSnapshot(s.rules, snap), {"kind 'prediction'", "no such kind"});
  snap = s.snapshot;
  snap.values.resize(2000, 0.5);
  ExpectRefused(CheckSnapshot(s.rules, snap), {"2000 values"});
  // A non-modular agent snapshots module 0 only.
  const Sample flat = SampleOf({"hunting", "flat-q", 0});
  snap = flat.snapshot;
  ASSERT_TRUE(CheckSnapshot(flat.rules, snap).ok());
  snap.module = 1;
  ExpectRefused(CheckSnapshot(flat.rules, snap), {"module 1"});
}

TEST(MetricsRulesTest, AnUnknownPairHasNoRules) {
  v1::RunSpec spec;
  spec.set_experiment("hunting");
  spec.set_agent("nobody");
  EXPECT_TRUE(absl::IsInvalidArgument(MetricsRulesOf(spec).status()));
}

}  // namespace
}  // namespace mmrl::runner
