// Tests of core/hunting/hunting_run.h for every hunting agent: a run is a
// pure function of (options, seed) down to the bit; trials are paired across
// agents by common random numbers; every TrialMetrics satisfies the task's
// invariants; and Snapshot() reports what the header documents.
#include "core/hunting/hunting_run.h"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include "core/hunting/cql.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_discrete.h"
#include "core/run.h"
#include "core/util/rng.h"

namespace mmrl::hunting {
namespace {

constexpr int kTrials = 300;
// The mean of per-step responsibilities, each summing to 1 up to rounding.
constexpr double kSumTol = 1e-12;

bool BitEqual(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

template <class Agent>
std::vector<TrialMetrics> RunTrials(const HuntingOptions& env, const typename Agent::Options& agent,
                                    uint64_t seed, int trials) {
  HuntingRun<Agent> run(env, agent, seed);
  std::vector<TrialMetrics> out(trials);
  for (TrialMetrics& m : out) run.RunTrial(&m);
  return out;
}

template <class Agent>
class HuntingRunTest : public ::testing::Test {};

using AgentTypes = ::testing::Types<FlatQAgent, CqlAgent, MmrlAgent>;

class AgentNames {
 public:
  template <class T>
  static std::string GetName(int) {
    if constexpr (std::is_same_v<T, FlatQAgent>) return "FlatQ";
    if constexpr (std::is_same_v<T, CqlAgent>) return "Cql";
    return "Mmrl";
  }
};
TYPED_TEST_SUITE(HuntingRunTest, AgentTypes, AgentNames);

TYPED_TEST(HuntingRunTest, SameSeedGivesBitIdenticalMetrics) {
  const typename TypeParam::Options agent;
  const std::vector<TrialMetrics> a = RunTrials<TypeParam>(HuntingOptions{}, agent, 1, kTrials);
  const std::vector<TrialMetrics> b = RunTrials<TypeParam>(HuntingOptions{}, agent, 1, kTrials);
  for (int k = 0; k < kTrials; ++k) {
    ASSERT_EQ(a[k].trial, b[k].trial) << k;
    ASSERT_EQ(a[k].steps, b[k].steps) << k;
    ASSERT_TRUE(BitEqual(a[k].reward, b[k].reward)) << k;
    ASSERT_EQ(a[k].terminated, b[k].terminated) << k;
    ASSERT_EQ(a[k].condition, b[k].condition) << k;
    ASSERT_TRUE(BitEqual(a[k].responsibility, b[k].responsibility)) << k;
    ASSERT_TRUE(BitEqual(a[k].likelihood, b[k].likelihood)) << k;
  }
}

TYPED_TEST(HuntingRunTest, DifferentSeedsGiveDifferentRuns) {
  const typename TypeParam::Options agent;
  const std::vector<TrialMetrics> a = RunTrials<TypeParam>(HuntingOptions{}, agent, 1, kTrials);
  const std::vector<TrialMetrics> b = RunTrials<TypeParam>(HuntingOptions{}, agent, 2, kTrials);
  int steps_differ = 0, condition_differ = 0;
  for (int k = 0; k < kTrials; ++k) {
    steps_differ += a[k].steps != b[k].steps;
    condition_differ += a[k].condition != b[k].condition;
  }
  // Independent prey kinds differ with probability 3/4 per trial.
  EXPECT_GT(condition_differ, kTrials / 2);
  EXPECT_GT(steps_differ, kTrials / 2);
}

// Invariants of every trial: steps in [1, 100]; reward +10 on the catch and
// -1 on every other step; a trial that was not caught ran the full 100 steps;
// the responsibilities average probability vectors; likelihoods are
// probabilities (MMRL: F_i(s'|s,u); CQ-L: exp(-e^2/2 sigma^2)).
TYPED_TEST(HuntingRunTest, TrialMetricsSatisfyInvariants) {
  HuntingRun<TypeParam> run(HuntingOptions{}, typename TypeParam::Options{}, 3);
  const int n = run.num_modules();
  EXPECT_EQ(n, (std::is_same_v<TypeParam, FlatQAgent> ? 0 : 4));
  TrialMetrics m;
  int caught = 0;
  for (int k = 0; k < kTrials; ++k) {
    run.RunTrial(&m);
    ASSERT_EQ(m.trial, k + 1);
    ASSERT_EQ(run.trials_done(), k + 1);
    ASSERT_GE(m.steps, 1);
    ASSERT_LE(m.steps, 100);
    ASSERT_EQ(m.reward, m.terminated ? 10.0 - (m.steps - 1) : -static_cast<double>(m.steps));
    if (!m.terminated) {
      ASSERT_EQ(m.steps, 100);
    }
    ASSERT_GE(m.condition, 0);
    ASSERT_LT(m.condition, kNumPreyKinds);
    ASSERT_EQ(static_cast<int>(m.responsibility.size()), n);
    ASSERT_EQ(static_cast<int>(m.likelihood.size()), n);
    if (n > 0) {
      ASSERT_NEAR(std::accumulate(m.responsibility.begin(), m.responsibility.end(), 0.0), 1.0,
                  kSumTol)
          << "trial " << k + 1;
      for (int i = 0; i < n; ++i) {
        ASSERT_GE(m.responsibility[i], 0.0);
        ASSERT_LE(m.responsibility[i], 1.0);
        ASSERT_GE(m.likelihood[i], 0.0);
        ASSERT_LE(m.likelihood[i], 1.0);
      }
    }
    caught += m.terminated;
  }
  EXPECT_GT(caught, 0);
}

// HuntingRun is exactly the documented composition: an env on stream
// DeriveSeed(seed, kStreamEnv), an agent on DeriveSeed(seed, kStreamAgent),
// and the loop Reset / BeginTrial / (Act, Step, Update)* of agent.h.
TYPED_TEST(HuntingRunTest, MatchesHandWrittenTrialLoop) {
  constexpr uint64_t kSeed = 11;
  constexpr int kLoopTrials = 100;
  const typename TypeParam::Options options;
  const std::vector<TrialMetrics> run =
      RunTrials<TypeParam>(HuntingOptions{}, options, kSeed, kLoopTrials);
  HuntingEnv env(HuntingOptions{}, DeriveSeed(kSeed, kStreamEnv));
  TypeParam agent(options, env.num_states(), DeriveSeed(kSeed, kStreamAgent));
  for (int k = 0; k < kLoopTrials; ++k) {
    int s = env.Reset();
    agent.BeginTrial();
    double reward = 0;
    bool terminated = false;
    while (!env.done()) {
      const int a = agent.Act(s);
      const HuntingEnv::StepResult r = env.Step(a);
      agent.Update({s, a, r.reward, r.state, r.terminated});
      reward += r.reward;
      terminated = r.terminated;
      s = r.state;
    }
    ASSERT_EQ(run[k].steps, env.steps()) << "trial " << k + 1;
    ASSERT_EQ(run[k].condition, env.prey_kind()) << "trial " << k + 1;
    ASSERT_EQ(run[k].terminated, terminated) << "trial " << k + 1;
    ASSERT_TRUE(BitEqual(run[k].reward, reward)) << "trial " << k + 1;
  }
}

// Common random numbers: the env stream is DeriveSeed(seed, kStreamEnv) and is
// used by Reset only, so trial k has the same prey kind for every agent (and
// the same as a bare HuntingEnv on that stream), whatever the agent does.
TEST(HuntingRunTest, AgentsShareTheTrialSequenceOfASeed) {
  for (uint64_t seed : {1ULL, 7ULL}) {
    const std::vector<TrialMetrics> flat =
        RunTrials<FlatQAgent>(HuntingOptions{}, FlatQOptions{}, seed, kTrials);
    const std::vector<TrialMetrics> cql =
        RunTrials<CqlAgent>(HuntingOptions{}, CqlOptions{}, seed, kTrials);
    const std::vector<TrialMetrics> mmrl =
        RunTrials<MmrlAgent>(HuntingOptions{}, MmrlOptions{}, seed, kTrials);
    MmrlOptions other;
    other.eta_f = 0.05;
    other.beta = 3;
    const std::vector<TrialMetrics> mmrl2 =
        RunTrials<MmrlAgent>(HuntingOptions{}, other, seed, kTrials);
    HuntingEnv env(HuntingOptions{}, DeriveSeed(seed, kStreamEnv));
    int steps_differ = 0;
    for (int k = 0; k < kTrials; ++k) {
      env.Reset();
      ASSERT_EQ(flat[k].condition, env.prey_kind()) << "trial " << k + 1;
      ASSERT_EQ(cql[k].condition, env.prey_kind()) << "trial " << k + 1;
      ASSERT_EQ(mmrl[k].condition, env.prey_kind()) << "trial " << k + 1;
      ASSERT_EQ(mmrl2[k].condition, env.prey_kind()) << "trial " << k + 1;
      steps_differ += flat[k].steps != mmrl[k].steps;
    }
    EXPECT_GT(steps_differ, 0);  // the agents did behave differently
  }
}

// ANY_CELL starts give 0-step trials: reward 0, caught, the prior 1/n as the
// responsibility and 0 as the likelihood (run.h).
TYPED_TEST(HuntingRunTest, ZeroStepTrialsUnderAnyCellStart) {
  HuntingOptions env;
  env.start_rule = StartRule::kAnyCell;
  HuntingRun<TypeParam> run(env, typename TypeParam::Options{}, 4);
  const int n = run.num_modules();
  TrialMetrics m;
  int zero_step = 0;
  for (int k = 0; k < kTrials; ++k) {
    run.RunTrial(&m);
    ASSERT_GE(m.steps, 0);
    ASSERT_LE(m.steps, 100);
    if (m.steps > 0) {
      ASSERT_EQ(m.reward, m.terminated ? 10.0 - (m.steps - 1) : -static_cast<double>(m.steps));
    } else {
      ++zero_step;
      EXPECT_TRUE(m.terminated);
      EXPECT_EQ(m.reward, 0.0);
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(m.responsibility[i], 1.0 / n);
        EXPECT_EQ(m.likelihood[i], 0.0);
      }
    }
  }
  // P(start on cell 0) = 1/49 per trial: about 6 in 300.
  EXPECT_GT(zero_step, 0);
}

// Snapshot(): MMRL reports per module a "value" (49 entries, V_i, 0 on the
// caught cell) and a "prediction" F_i(.|(2,1), stay) (49 non-negative entries,
// summing to at most 1); flat Q one "value"; CQ-L one "value" per module.
TYPED_TEST(HuntingRunTest, SnapshotReportsDocumentedKinds) {
  for (CatchRule rule : {CatchRule::kSimultaneous, CatchRule::kHunterFirst}) {
    HuntingOptions env;
    env.catch_rule = rule;
    HuntingRun<TypeParam> run(env, typename TypeParam::Options{}, 5);
    TrialMetrics m;
    for (int k = 0; k < 50; ++k) run.RunTrial(&m);
    std::vector<ModuleSnapshot> snaps = {ModuleSnapshot{}};  // Snapshot appends
    run.Snapshot(&snaps);
    snaps.erase(snaps.begin());
    const bool is_mmrl = std::is_same_v<TypeParam, MmrlAgent>;
    const int modules = std::max(run.num_modules(), 1);
    ASSERT_EQ(static_cast<int>(snaps.size()), modules * (is_mmrl ? 2 : 1));
    const HuntingDynamics& dyn = run.env().dynamics();
    size_t k = 0;
    for (int i = 0; i < modules; ++i) {
      const ModuleSnapshot& value = snaps[k++];
      EXPECT_EQ(value.trial, 50);
      EXPECT_EQ(value.module, i);
      EXPECT_EQ(value.kind, "value");
      ASSERT_EQ(value.values.size(), 49u);
      for (int c = 0; c < kCells; ++c) {
        const double want = dyn.IsCaught(c) ? 0.0 : run.agent().ModuleValue(i, c);
        EXPECT_EQ(value.values[c], want) << "module " << i << " cell " << c;
      }
      if (rule == CatchRule::kSimultaneous) {
        EXPECT_EQ(value.values[0], 0.0);
      }
      if constexpr (std::is_same_v<TypeParam, MmrlAgent>) {
        const ModuleSnapshot& pred = snaps[k++];
        EXPECT_EQ(pred.trial, 50);
        EXPECT_EQ(pred.module, i);
        EXPECT_EQ(pred.kind, "prediction");
        ASSERT_EQ(pred.values.size(), 49u);
        double sum = 0;
        for (int c = 0; c < kCells; ++c) {
          EXPECT_GE(pred.values[c], 0.0);
          EXPECT_EQ(pred.values[c], run.agent().F(i, CellIndex(2, 1), 4, c));
          sum += pred.values[c];
        }
        EXPECT_LE(sum, 1.0 + 1e-12);
        // 49 of the row's cells: all of it, except the caught index 49 of HUNTER_FIRST.
        const double rest = rule == CatchRule::kHunterFirst ? run.agent().F(i, 9, 4, 49) : 0.0;
        EXPECT_NEAR(sum + rest, 1.0, 1e-9);
      }
    }
  }
}

}  // namespace
}  // namespace mmrl::hunting
