// Tests of the hunting agents and their numerical helpers: a uniformly random
// hunter against SPEC 1's reference number, Gibbs sampling and log
// normalisation (core/util/gibbs.h), and hand-worked updates of flat
// Q-learning (core/hunting/flat_q.h, SPEC 2.1), modified CQ-L
// (core/hunting/cql.h, eqs 49-54, SPEC 2.2) and discrete MMRL
// (core/hunting/mmrl_discrete.h, eqs 21-22, 32, 37, SPEC 2.3).
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <span>
#include <vector>

#include <gtest/gtest.h>

#include "core/hunting/cql.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/hunting_run.h"
#include "core/hunting/mmrl_discrete.h"
#include "core/hunting/oracle_q.h"
#include "core/util/gibbs.h"
#include "core/util/rng.h"

namespace mmrl::hunting {
namespace {

// A frequency is accepted within this many binomial standard deviations.
constexpr double kSigmaBound = 5.0;
// Hand-worked updates repeat the agent's arithmetic in another order.
constexpr double kArithTol = 1e-12;
// A probability vector sums to 1 up to rounding.
constexpr double kSumTol = 1e-12;
// A uniform vector computed through log-space normalisation of log weights of
// magnitude up to ~100 is 1/n up to a few ulps of those logs.
constexpr double kUniformTol = 1e-13;

double LogSumExp(const std::vector<double>& x) {
  const double m = *std::max_element(x.begin(), x.end());
  double s = 0;
  for (double v : x) s += std::exp(v - m);
  return m + std::log(s);
}

std::vector<double> Softmax(const std::vector<double>& q, double beta) {
  std::vector<double> scaled(q.size());
  for (size_t k = 0; k < q.size(); ++k) scaled[k] = beta * q[k];
  const double lse = LogSumExp(scaled);
  std::vector<double> p(q.size());
  for (size_t k = 0; k < q.size(); ++k) p[k] = std::exp(scaled[k] - lse);
  return p;
}

// Expects the empirical frequencies of `counts` to match `p` within
// kSigmaBound binomial standard deviations.
void ExpectFrequencies(const std::vector<int>& counts, const std::vector<double>& p, int draws) {
  ASSERT_EQ(counts.size(), p.size());
  for (size_t k = 0; k < p.size(); ++k) {
    const double sd = std::sqrt(draws * p[k] * (1 - p[k]));
    EXPECT_NEAR(counts[k], draws * p[k], kSigmaBound * sd + 1e-9) << "action " << k;
  }
}

double Sum(std::span<const double> x) { return std::accumulate(x.begin(), x.end(), 0.0); }

// ------------------------------------------------------ random hunter ----

// SPEC 1 and 8: a uniformly random hunter takes E[min(steps, 100)] = 41.59
// (SIMULTANEOUS, 48-cell start); over 20 000 trials within 0.6.
TEST(RandomHunterTest, MeanStepsIs41_59) {
  constexpr int kTrials = 20000;
  constexpr double kReference = 41.59, kBand = 0.6;
  HuntingEnv env(HuntingOptions{}, DeriveSeed(1, kStreamEnv));
  Rng hunter(DeriveSeed(1, kStreamAgent));
  long total = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    env.Reset();
    while (!env.done()) env.Step(static_cast<int>(hunter.UniformInt(kNumActions)));
    total += env.steps();
  }
  EXPECT_NEAR(static_cast<double>(total) / kTrials, kReference, kBand);
}

// The same number exactly: propagate the start distribution (uniform over
// the 48 cells and 4 kinds) through the random policy's Markov chain;
// E[min(T, 100)] = sum_{k<100} P(T > k).
TEST(RandomHunterTest, ExactExpectationRoundsTo41_59) {
  const HuntingDynamics dyn(CatchRule::kSimultaneous);
  double expected = 0;
  for (int p = 0; p < kNumPreyKinds; ++p) {
    std::vector<double> alive(kCells, 1.0 / 48);
    alive[0] = 0;
    for (int k = 0; k < 100; ++k) {
      std::vector<double> next(kCells, 0.0);
      for (int s = 1; s < kCells; ++s) {
        expected += alive[s] / kNumPreyKinds;
        for (int a = 0; a < kNumActions; ++a) {
          const HuntingDynamics::Outcome o = dyn.Next(s, a, p);
          if (!o.caught) next[o.next_state] += alive[s] / kNumActions;
        }
      }
      alive = next;
    }
  }
  EXPECT_NEAR(expected, 41.59, 0.005);
}

// ------------------------------------------------------------- Gibbs ----

TEST(SampleGibbsTest, FrequenciesMatchSoftmax) {
  constexpr int kDraws = 200000;
  const std::vector<double> q = {0.0, 1.0, 2.0, -1.0, 0.5};
  for (double beta : {1.0, 2.5}) {
    Rng rng(11);
    std::vector<int> counts(q.size(), 0);
    for (int k = 0; k < kDraws; ++k) ++counts[SampleGibbs(q.data(), 5, beta, rng)];
    ExpectFrequencies(counts, Softmax(q, beta), kDraws);
  }
}

TEST(SampleGibbsTest, BetaZeroIsUniform) {
  constexpr int kDraws = 100000;
  const std::vector<double> q = {5.0, -3.0, 100.0, 0.0, 1.0};
  Rng rng(12);
  std::vector<int> counts(q.size(), 0);
  for (int k = 0; k < kDraws; ++k) ++counts[SampleGibbs(q.data(), 5, 0.0, rng)];
  ExpectFrequencies(counts, std::vector<double>(5, 0.2), kDraws);
}

TEST(SampleGibbsTest, HugeAndDegenerateValues) {
  Rng rng(13);
  // One action: always 0.
  const double one[] = {-1e300};
  for (int k = 0; k < 100; ++k) ASSERT_EQ(SampleGibbs(one, 1, 1.0, rng), 0);
  // A gap of 1000 nats: the others have probability exp(-1000) = 0.
  const double gap[] = {-1000.0, 0.0, -2000.0};
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(SampleGibbs(gap, 3, 1.0, rng), 1);
  // Huge equal values do not overflow: 50/50.
  const double huge[] = {1e300, 1e300};
  int first = 0;
  for (int k = 0; k < 10000; ++k) first += SampleGibbs(huge, 2, 1.0, rng) == 0;
  EXPECT_NEAR(first, 5000, kSigmaBound * 50);
  // A very large beta is greedy.
  const double q[] = {0.1, 0.3, 0.2};
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(SampleGibbs(q, 3, 1e5, rng), 1);
}

// The contract is one uniform variate per call, so that an agent's engine
// advances by the same amount whatever the action values are.
TEST(SampleGibbsTest, ConsumesExactlyOneUniform) {
  const double q[] = {0.0, 1.0, 2.0, 3.0, 4.0};
  for (double beta : {0.0, 1.0, 1e5}) {
    Rng a(14), b(14);
    for (int k = 0; k < 100; ++k) {
      SampleGibbs(q, 5, beta, a);
      b.Uniform();
    }
    EXPECT_EQ(a.NextU64(), b.NextU64()) << "beta " << beta;
  }
}

TEST(SampleGibbsDeathTest, RejectsBadActionCounts) {
  Rng rng(1);
  const double q[kMaxGibbsActions + 1] = {};
  EXPECT_DEATH(SampleGibbs(q, 0, 1.0, rng), "n = 0");
  EXPECT_DEATH(SampleGibbs(q, kMaxGibbsActions + 1, 1.0, rng), "n = 9");
}

// ------------------------------------------------------- NormaliseLog ----

TEST(NormaliseLogTest, GivesProbabilitiesAndNormalisedLogs) {
  double log_p[] = {std::log(1.0), std::log(2.0), std::log(3.0), std::log(4.0)};
  double p[4];
  NormaliseLog(log_p, p, 4);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(p[k], (k + 1) / 10.0, kArithTol);
    EXPECT_NEAR(log_p[k], std::log((k + 1) / 10.0), kArithTol);
    EXPECT_DOUBLE_EQ(std::exp(log_p[k]), p[k]);
  }
  EXPECT_NEAR(p[0] + p[1] + p[2] + p[3], 1.0, kSumTol);
}

TEST(NormaliseLogTest, HandlesVeryNegativeLogWeights) {
  // exp(-1000) underflows to 0; the ratio 3:1 must survive.
  double a[] = {-1000.0, -1000.0 - std::log(3.0)};
  double pa[2];
  NormaliseLog(a, pa, 2);
  EXPECT_NEAR(pa[0], 0.75, kArithTol);
  EXPECT_NEAR(pa[1], 0.25, kArithTol);
  // Equal and hugely negative: uniform.
  double b[] = {-1e5, -1e5, -1e5, -1e5};
  double pb[4];
  NormaliseLog(b, pb, 4);
  for (double v : pb) EXPECT_NEAR(v, 0.25, kArithTol);
  // One weight beyond any other: all the mass, and the logs stay finite.
  double c[] = {-1e308, 0.0, -1e300};
  double pc[3];
  NormaliseLog(c, pc, 3);
  EXPECT_EQ(pc[0], 0.0);
  EXPECT_EQ(pc[1], 1.0);
  EXPECT_EQ(pc[2], 0.0);
  for (double v : c) EXPECT_TRUE(std::isfinite(v));
  EXPECT_EQ(c[1], 0.0);
  // A single weight: probability 1 whatever its value.
  double d[] = {-12345.0};
  double pd[1];
  NormaliseLog(d, pd, 1);
  EXPECT_EQ(pd[0], 1.0);
  EXPECT_EQ(d[0], 0.0);
}

TEST(NormaliseLogTest, IsIdempotent) {
  Rng rng(15);
  double l[8], p[8], p2[8];
  for (double& v : l) v = -50 * rng.Uniform();
  NormaliseLog(l, p, 8);
  double copy[8];
  std::copy(l, l + 8, copy);
  NormaliseLog(copy, p2, 8);
  double sum = 0;
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(copy[k], l[k], kArithTol);
    EXPECT_NEAR(p2[k], p[k], kArithTol);
    sum += p[k];
  }
  EXPECT_NEAR(sum, 1.0, kSumTol);
}

// ------------------------------------------------------------ flat Q ----

TEST(FlatQAgentTest, HandWorkedUpdates) {
  FlatQAgent agent(FlatQOptions{}, kCells, 1);
  for (int s = 0; s < kCells; ++s) {
    for (int a = 0; a < kNumActions; ++a) ASSERT_EQ(agent.q(s, a), 0.0);
  }
  // From Q = 0, r = -1, non-terminal: Q = 0.1 (-1 + 0.9 * 0 - 0) = -0.1.
  agent.Update({5, 2, -1.0, 8, false});
  EXPECT_DOUBLE_EQ(agent.q(5, 2), -0.1);
  // Terminal with r = 10: Q = 0.1 * 10 = 1.
  agent.Update({6, 4, 10.0, 0, true});
  EXPECT_DOUBLE_EQ(agent.q(6, 4), 1.0);
  // Nothing else moved.
  for (int s = 0; s < kCells; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      if ((s == 5 && a == 2) || (s == 6 && a == 4)) continue;
      ASSERT_EQ(agent.q(s, a), 0.0) << s << " " << a;
    }
  }
  agent.Update({6, 0, -1.0, 8, false});  // Q(6, .) = {-0.1, 0, 0, 0, 1}
  EXPECT_DOUBLE_EQ(agent.ModuleValue(0, 6), 1.0);
  // A truncated (non-terminal) transition bootstraps gamma max Q(s') = 0.9:
  // Q = 0.1 (-1 + 0.9) = -0.01.
  agent.Update({5, 1, -1.0, 6, false});
  EXPECT_NEAR(agent.q(5, 1), -0.01, kArithTol);
  // The same transition marked terminal does not: Q = -0.1.
  agent.Update({5, 3, -1.0, 6, true});
  EXPECT_DOUBLE_EQ(agent.q(5, 3), -0.1);
  // A second update moves a tenth of the way again: -0.1 + 0.1 (-1 + 0.1) = -0.19.
  agent.Update({5, 2, -1.0, 8, false});
  EXPECT_NEAR(agent.q(5, 2), -0.19, kArithTol);
}

TEST(FlatQAgentTest, ActIsGibbsOverQ) {
  constexpr int kDraws = 50000;
  FlatQAgent agent(FlatQOptions{}, kCells, 2);
  agent.Update({7, 0, 10.0, 0, true});    // Q(7,0) = 1
  agent.Update({7, 3, -1.0, 20, false});  // Q(7,3) = -0.1
  std::vector<int> counts(kNumActions, 0);
  for (int k = 0; k < kDraws; ++k) ++counts[agent.Act(7)];
  ExpectFrequencies(counts, Softmax({1.0, 0.0, 0.0, -0.1, 0.0}, 1.0), kDraws);
}

// ------------------------------------------------------------ oracle Q ----

TEST(OracleQAgentTest, OnlyTheToldTableActsAndLearns) {
  OracleQAgent agent(FlatQOptions{}, kCells, 1);
  agent.TellContext(2);
  EXPECT_EQ(std::vector<double>(agent.responsibilities().begin(), agent.responsibilities().end()),
            (std::vector<double>{0, 0, 1, 0}));
  agent.Update({6, 4, 10.0, 0, true});  // Q_2(6, 4) = 0.1 * 10 = 1
  for (int k = 0; k < kNumPreyKinds; ++k) {
    EXPECT_DOUBLE_EQ(agent.ModuleValue(k, 6), k == 2 ? 1.0 : 0.0) << k;
  }
  agent.TellContext(0);
  EXPECT_EQ(agent.responsibilities()[0], 1.0);
  EXPECT_EQ(agent.responsibilities()[2], 0.0);
  // Table 0 bootstraps from its own values (0), not from table 2's.
  agent.Update({5, 1, -1.0, 6, false});
  EXPECT_DOUBLE_EQ(agent.ModuleValue(0, 5), 0.0);  // max over {-0.1, 0, 0, 0, 0}
  EXPECT_DOUBLE_EQ(agent.ModuleValue(2, 6), 1.0);
}

// Told one kind throughout, the oracle is flat Q-learning: the same draws
// from the same seed and the same values after the same transitions.
TEST(OracleQAgentTest, OneKindIsFlatQ) {
  OracleQAgent oracle(FlatQOptions{}, kCells, 9);
  FlatQAgent flat(FlatQOptions{}, kCells, 9);
  oracle.TellContext(3);
  for (int k = 0; k < 2000; ++k) {
    const int s = k % kCells;
    const int a = oracle.Act(s);
    ASSERT_EQ(a, flat.Act(s)) << k;
    const Transition t{s, a, (k % 7 == 0) ? 10.0 : -1.0, (s * 5 + a) % kCells, k % 7 == 0};
    oracle.Update(t);
    flat.Update(t);
  }
  for (int s = 0; s < kCells; ++s) ASSERT_EQ(oracle.ModuleValue(3, s), flat.ModuleValue(0, s));
}

// The run tells the oracle each trial's prey kind: its responsibility is one
// on the trial's condition, and it hunts near the optimum (3.04) where flat Q
// does not (SPEC 8: F_flatQ ~ 21).
TEST(OracleQAgentTest, TheRunTellsItThePreyKind) {
  HuntingRun<OracleQAgent> run(HuntingOptions{}, FlatQOptions{}, 1);
  TrialMetrics m;
  double late_steps = 0;
  for (int t = 1; t <= 3000; ++t) {
    run.RunTrial(&m);
    ASSERT_EQ(m.responsibility.size(), 4u);
    for (int k = 0; k < 4; ++k) ASSERT_EQ(m.responsibility[k], k == m.condition ? 1.0 : 0.0);
    if (t > 2500) late_steps += m.steps / 500.0;
  }
  EXPECT_LT(late_steps, 4.0);
}

TEST(FlatQOptionsTest, ValidateRejectsOutOfRangeValues) {
  EXPECT_EQ(FlatQOptions{}.Validate(), "");
  FlatQOptions o;
  o.gamma = 1.0;
  EXPECT_NE(o.Validate(), "");
  o = FlatQOptions{};
  o.eta = 0.0;
  EXPECT_NE(o.Validate(), "");
  o = FlatQOptions{};
  o.beta = -1.0;
  EXPECT_NE(o.Validate(), "");
}

// ------------------------------------------------------------- CQ-L ----

std::vector<double> Span(std::span<const double> s) { return {s.begin(), s.end()}; }

// The agent's composite Q(s, .) under gate g, eq 50, from its accessors.
std::array<double, kNumActions> Composite(const CqlAgent& agent, const std::vector<double>& g,
                                          int s) {
  std::array<double, kNumActions> q{};
  for (size_t i = 0; i < g.size(); ++i) {
    for (int u = 0; u < kNumActions; ++u) q[u] += g[i] * agent.q(static_cast<int>(i), s, u);
  }
  return q;
}

// One step of eqs 49-54 worked out by hand from the accessors, in the
// probability domain (the agent works in log space).
struct CqlExpectation {
  std::vector<double> e, likelihood, lambda, q_after;
};

CqlExpectation ExpectCqlUpdate(const CqlAgent& agent, const CqlOptions& o,
                               const std::vector<double>& g, const Transition& t) {
  const int n = o.modules;
  double max_next = 0;
  if (!t.terminated) {
    const auto qn = Composite(agent, g, t.next_state);
    max_next = *std::max_element(qn.begin(), qn.end());
  }
  const double target = t.reward + o.gamma * max_next;  // eq 52
  CqlExpectation x;
  double z = 0;
  for (int i = 0; i < n; ++i) {
    x.e.push_back(target - agent.q(i, t.state, t.action));
    x.likelihood.push_back(std::exp(-x.e[i] * x.e[i] / (2 * o.sigma * o.sigma)));  // eq 53
    x.lambda.push_back(g[i] * x.likelihood[i]);
    z += x.lambda[i];
  }
  for (int i = 0; i < n; ++i) {
    x.lambda[i] /= z;  // eq 54
    x.q_after.push_back(agent.q(i, t.state, t.action) + o.eta * x.lambda[i] * x.e[i]);
  }
  return x;
}

std::vector<double> ExpectGate(const std::vector<double>& lambda, double alpha) {
  std::vector<double> g(lambda.size());
  double z = 0;
  for (size_t i = 0; i < lambda.size(); ++i) z += g[i] = std::pow(lambda[i], alpha);  // eq 49
  for (double& v : g) v /= z;
  return g;
}

TEST(CqlAgentTest, HandWorkedGatePosteriorAndModuleUpdate) {
  for (double alpha : {0.99, 0.5, 1.0, 0.0}) {
    CqlOptions o;
    o.init_sd = 1.0;  // modules differ clearly, so lambda leaves 1/n
    o.alpha = alpha;
    CqlAgent agent(o, kCells, 21);
    agent.BeginTrial();
    for (double l : agent.responsibilities()) EXPECT_EQ(l, 0.25);
    for (double l : agent.likelihoods()) EXPECT_EQ(l, 0.0);

    // Step 1: the gate of a uniform lambda is uniform.
    const int s1 = CellIndex(3, 1), s2 = CellIndex(3, 2);
    const int a1 = agent.Act(s1);
    std::vector<double> g = Span(agent.gate());
    for (double v : g) EXPECT_NEAR(v, 0.25, kArithTol);
    const Transition t1{s1, a1, -1.0, s2, false};
    const CqlExpectation x1 = ExpectCqlUpdate(agent, o, g, t1);
    agent.Update(t1);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(agent.likelihoods()[i], x1.likelihood[i], kArithTol) << "alpha " << alpha;
      EXPECT_NEAR(agent.responsibilities()[i], x1.lambda[i], kArithTol) << "alpha " << alpha;
      EXPECT_NEAR(agent.q(i, s1, a1), x1.q_after[i], kArithTol) << "alpha " << alpha;
    }
    EXPECT_NEAR(Sum(agent.responsibilities()), 1.0, kSumTol);
    // The modules' TD errors differ by O(1), so lambda is far from uniform.
    const auto [lo, hi] = std::minmax_element(x1.lambda.begin(), x1.lambda.end());
    EXPECT_GT(*hi - *lo, 0.05);

    // Step 2: the gate is lambda^alpha normalised (eq 49), then a terminal
    // transition: the target is r alone, although Q_i(0, .) is not 0 here
    // (init_sd = 1), so a bootstrap would show.
    const int a2 = agent.Act(s2);
    const std::vector<double> g2_want = ExpectGate(x1.lambda, alpha);
    g = Span(agent.gate());
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(g[i], g2_want[i], kArithTol) << "alpha " << alpha;
    const Transition t2{s2, a2, 10.0, 0, true};
    const CqlExpectation x2 = ExpectCqlUpdate(agent, o, g, t2);
    agent.Update(t2);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(agent.responsibilities()[i], x2.lambda[i], kArithTol) << "alpha " << alpha;
      EXPECT_NEAR(agent.q(i, s2, a2), x2.q_after[i], kArithTol) << "alpha " << alpha;
    }
  }
}

// The limits of eq 49: alpha = 1 gives g = lambda (no forgetting), alpha = 0
// the uniform gate (no temporal continuity).
TEST(CqlAgentTest, GateLimitsOfAlpha) {
  for (double alpha : {1.0, 0.0}) {
    CqlOptions o;
    o.init_sd = 1.0;
    o.alpha = alpha;
    CqlAgent agent(o, kCells, 22);
    agent.BeginTrial();
    agent.Update({10, agent.Act(10), -1.0, 17, false});
    const std::vector<double> lambda = Span(agent.responsibilities());
    agent.Act(17);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(agent.gate()[i], alpha == 1.0 ? lambda[i] : 0.25, kArithTol);
    }
  }
}

// With init_sd = 0 all Q_i start at exactly 0, every module sees the same TD
// error, and lambda stays exactly uniform for ever.
TEST(CqlAgentTest, IdenticalModulesKeepUniformResponsibility) {
  CqlOptions o;
  o.init_sd = 0.0;
  CqlAgent agent(o, kCells, 23);
  for (int i = 0; i < 4; ++i) {
    for (int s = 0; s < kCells; ++s) {
      for (int a = 0; a < kNumActions; ++a) ASSERT_EQ(agent.q(i, s, a), 0.0);
    }
  }
  HuntingEnv env(HuntingOptions{}, 24);
  for (int trial = 0; trial < 30; ++trial) {
    int s = env.Reset();
    agent.BeginTrial();
    while (!env.done()) {
      const int a = agent.Act(s);
      for (double g : agent.gate()) ASSERT_NEAR(g, 0.25, kUniformTol);
      const HuntingEnv::StepResult r = env.Step(a);
      agent.Update({s, a, r.reward, r.state, r.terminated});
      for (int i = 0; i < 4; ++i) {
        // Identical arithmetic for every module gives bit-equal values; the
        // log-space normalisation leaves only rounding next to 1/4.
        ASSERT_EQ(agent.responsibilities()[i], agent.responsibilities()[0]);
        ASSERT_NEAR(agent.responsibilities()[i], 0.25, kUniformTol);
        ASSERT_EQ(agent.likelihoods()[i], agent.likelihoods()[0]);
        ASSERT_EQ(agent.q(i, s, a), agent.q(0, s, a));
      }
      s = r.state;
    }
  }
  // Learning did happen (so the check above was not vacuous).
  double moved = 0;
  for (int s = 0; s < kCells; ++s) {
    for (int a = 0; a < kNumActions; ++a) moved += std::abs(agent.q(0, s, a));
  }
  EXPECT_GT(moved, 0.0);
}

TEST(CqlAgentTest, ConstructedAgentStartsWithUniformResponsibilityAndGate) {
  CqlOptions o;
  o.modules = 5;
  const CqlAgent agent(o, kCells, 27);
  for (double l : agent.responsibilities()) EXPECT_EQ(l, 0.2);
  for (double g : agent.gate()) EXPECT_EQ(g, 0.2);
  for (double l : agent.likelihoods()) EXPECT_EQ(l, 0.0);
}

TEST(CqlAgentTest, BeginTrialResetsResponsibilityToUniform) {
  CqlOptions o;
  o.init_sd = 1.0;
  CqlAgent agent(o, kCells, 25);
  agent.BeginTrial();
  for (int k = 0; k < 5; ++k) {
    const int s = CellIndex(1 + k, 2);
    agent.Update({s, agent.Act(s), -1.0, CellIndex(2 + k, 3), false});
  }
  const std::vector<double> lambda = Span(agent.responsibilities());
  const auto [lo, hi] = std::minmax_element(lambda.begin(), lambda.end());
  ASSERT_GT(*hi - *lo, 0.01);  // not uniform before the reset
  agent.BeginTrial();
  for (double l : agent.responsibilities()) EXPECT_EQ(l, 0.25);
  for (double l : agent.likelihoods()) EXPECT_EQ(l, 0.0);
  agent.Act(3);
  for (double g : agent.gate()) EXPECT_NEAR(g, 0.25, kArithTol);
}

TEST(CqlAgentTest, ActIsGibbsOverCompositeQ) {
  constexpr int kDraws = 50000;
  CqlOptions o;
  o.init_sd = 1.0;
  CqlAgent agent(o, kCells, 26);
  agent.BeginTrial();
  agent.Update({10, agent.Act(10), -1.0, 17, false});
  agent.Act(17);  // sets the gate for this step; further Acts recompute the same gate
  const std::vector<double> g = Span(agent.gate());
  const auto q = Composite(agent, g, 17);
  std::vector<int> counts(kNumActions, 0);
  for (int k = 0; k < kDraws; ++k) ++counts[agent.Act(17)];
  ExpectFrequencies(counts, Softmax({q.begin(), q.end()}, 1.0), kDraws);
}

// ------------------------------------------------------------- MMRL ----

void ExpectRowsNormalised(const MmrlAgent& agent, int modules, int num_states) {
  for (int i = 0; i < modules; ++i) {
    for (int s = 0; s < num_states; ++s) {
      for (int u = 0; u < kNumActions; ++u) {
        double sum = 0;
        for (int j = 0; j < num_states; ++j) {
          const double f = agent.F(i, s, u, j);
          ASSERT_GE(f, 0.0);
          sum += f;
        }
        ASSERT_NEAR(sum, 1.0, 1e-9) << "module " << i << " s=" << s << " u=" << u;
      }
    }
  }
}

TEST(MmrlAgentTest, InitialModelsAreNormalisedRandomRowsWithZeroRewardAndValue) {
  for (CatchRule rule : {CatchRule::kSimultaneous, CatchRule::kHunterFirst}) {
    const int n_states = HuntingDynamics(rule).num_states();
    MmrlAgent agent(MmrlOptions{}, n_states, 31);
    ExpectRowsNormalised(agent, 4, n_states);
    for (int i = 0; i < 4; ++i) {
      for (int s = 0; s < n_states; ++s) {
        ASSERT_EQ(agent.V(i, s), 0.0);
        for (int u = 0; u < kNumActions; ++u) {
          ASSERT_EQ(agent.r(i, s, u), 0.0);
          // normalise(U(0,1) + 1e-3): every entry at least 1e-3 / (n (1 + 1e-3)).
          for (int j = 0; j < n_states; ++j) ASSERT_GT(agent.F(i, s, u, j), 1e-3 / (n_states + 1));
        }
      }
    }
    // The modules differ (SPEC 2.3.7: the random F is essential).
    EXPECT_NE(agent.F(0, 9, 4, 17), agent.F(1, 9, 4, 17));
    for (double l : agent.responsibilities()) EXPECT_EQ(l, 0.25);
  }
}

// Four transitions worked by hand: the temporal prior (eqs 21-22), the F,
// r and V updates weighted by the posterior, and terminal steps.
TEST(MmrlAgentTest, HandWorkedTransitions) {
  const MmrlOptions o;
  MmrlAgent agent(o, kCells, 32);
  agent.BeginTrial();
  const int n = 4;
  std::vector<double> log_lambda(n, std::log(0.25));

  // Applies one transition, checking lambda, F, r and V against the formulas.
  auto step = [&](const Transition& t) {
    std::vector<double> f_old(n), row_old(static_cast<size_t>(n) * kCells);
    std::vector<double> r_old(n), v_s(n), v_next(n);
    for (int i = 0; i < n; ++i) {
      f_old[i] = agent.F(i, t.state, t.action, t.next_state);
      for (int j = 0; j < kCells; ++j) row_old[i * kCells + j] = agent.F(i, t.state, t.action, j);
      r_old[i] = agent.r(i, t.state, t.action);
      v_s[i] = agent.V(i, t.state);
      v_next[i] = agent.V(i, t.next_state);
    }
    // log lambda_i <- alpha log lambda_i + log F_i(s'|s,u) - logsumexp.
    for (int i = 0; i < n; ++i) log_lambda[i] = o.alpha * log_lambda[i] + std::log(f_old[i]);
    const double lse = LogSumExp(log_lambda);
    std::vector<double> lambda(n);
    for (int i = 0; i < n; ++i) lambda[i] = std::exp(log_lambda[i] -= lse);
    double vs = 0, vn = 0;
    for (int i = 0; i < n; ++i) {
      vs += lambda[i] * v_s[i];
      vn += lambda[i] * v_next[i];
    }
    const double delta = t.reward + (t.terminated ? 0.0 : o.gamma * vn) - vs;

    agent.Update(t);

    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(agent.likelihoods()[i], f_old[i]);
      EXPECT_NEAR(agent.responsibilities()[i], lambda[i], kArithTol) << "module " << i;
      const double k = o.eta_f * lambda[i];
      double sum = 0;
      for (int j = 0; j < kCells; ++j) {
        const double want = (1 - k) * row_old[i * kCells + j] + (j == t.next_state ? k : 0.0);
        EXPECT_NEAR(agent.F(i, t.state, t.action, j), want, kArithTol) << i << " " << j;
        sum += agent.F(i, t.state, t.action, j);
      }
      EXPECT_NEAR(sum, 1.0, kSumTol);
      EXPECT_NEAR(agent.r(i, t.state, t.action),
                  r_old[i] + o.eta_r * lambda[i] * (t.reward - r_old[i]), kArithTol);
      EXPECT_NEAR(agent.V(i, t.state), v_s[i] + o.eta_v * lambda[i] * delta, kArithTol);
    }
    return lambda;
  };

  const int s1 = CellIndex(3, 1), s2 = CellIndex(2, 4), s3 = CellIndex(1, 3);
  const double f_other = agent.F(2, s2, 1, 5);
  // 1: from V = 0, delta = r = -1, so V_i(s1) = -0.2 lambda_i, r_i = -0.2 lambda_i.
  const std::vector<double> l1 = step({s1, 2, -1.0, s3, false});
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(agent.V(i, s1), -0.2 * l1[i], kArithTol);
    EXPECT_NEAR(agent.r(i, s1, 2), -0.2 * l1[i], kArithTol);
  }
  EXPECT_EQ(agent.F(2, s2, 1, 5), f_other);  // another row is untouched
  // 2: into s1, whose V is now non-zero: delta = -1 + 0.9 sum_j lambda_j V_j(s1).
  step({s2, 0, -1.0, s1, false});
  // 3: terminal from s1: delta = 10 - V(s1); V of the caught state stays 0.
  step({s1, 4, 10.0, 0, true});
  for (int i = 0; i < n; ++i) EXPECT_EQ(agent.V(i, 0), 0.0);
  // 4: a transition flagged terminal does not bootstrap even into a state
  // whose V is not 0 (here s1): delta = r - V(s2).
  for (int i = 0; i < n; ++i) ASSERT_NE(agent.V(i, s1), 0.0);
  step({s2, 1, 10.0, s1, true});
  // The temporal prior carried lambda across the four steps (not reset).
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(std::log(agent.responsibilities()[i]), log_lambda[i], 1e-10);
  }
}

// q(s,u) = sum_i lambda_i [ r_i(s,u) + gamma sum_s' F_i(s'|s,u) V_i(s') ] (eq 32),
// and Act samples exp(beta q).
TEST(MmrlAgentTest, ActionValuesAndActFollowEq32And33) {
  constexpr int kDraws = 50000;
  MmrlOptions o;
  MmrlAgent agent(o, kCells, 33);
  HuntingEnv env(HuntingOptions{}, 34);
  for (int trial = 0; trial < 20; ++trial) {  // learn something
    int s = env.Reset();
    agent.BeginTrial();
    while (!env.done()) {
      const int a = agent.Act(s);
      const HuntingEnv::StepResult r = env.Step(a);
      agent.Update({s, a, r.reward, r.state, r.terminated});
      s = r.state;
    }
  }
  // Mid-trial responsibilities.
  agent.BeginTrial();
  agent.Update({CellIndex(2, 2), 4, -1.0, CellIndex(3, 3), false});
  const int s = CellIndex(3, 3);
  double q[kNumActions];
  agent.ActionValues(s, q);
  std::vector<double> want(kNumActions, 0.0);
  for (int u = 0; u < kNumActions; ++u) {
    for (int i = 0; i < 4; ++i) {
      double ev = 0;
      for (int j = 0; j < kCells; ++j) ev += agent.F(i, s, u, j) * agent.V(i, j);
      want[u] += agent.responsibilities()[i] * (agent.r(i, s, u) + o.gamma * ev);
    }
    EXPECT_NEAR(q[u], want[u], kArithTol) << "u=" << u;
  }
  EXPECT_NE(want[0], want[1]);  // learning made the actions differ
  std::vector<int> counts(kNumActions, 0);
  for (int k = 0; k < kDraws; ++k) ++counts[agent.Act(s)];
  ExpectFrequencies(counts, Softmax(want, o.beta), kDraws);
}

// Rows stay normalised, responsibilities sum to 1, likelihoods are
// probabilities, and V of the caught state stays 0, over many trials under
// every catch rule (caught index 49 under HUNTER_FIRST).
TEST(MmrlAgentTest, InvariantsHoldOverManyUpdates) {
  for (CatchRule rule :
       {CatchRule::kSimultaneous, CatchRule::kHunterFirst, CatchRule::kHunterFirstAny}) {
    HuntingOptions eo;
    eo.catch_rule = rule;
    HuntingEnv env(eo, 35);
    MmrlAgent agent(MmrlOptions{}, env.num_states(), 36);
    const int caught = env.dynamics().caught_state();
    for (int trial = 0; trial < 60; ++trial) {
      int s = env.Reset();
      agent.BeginTrial();
      while (!env.done()) {
        const int a = agent.Act(s);
        const HuntingEnv::StepResult r = env.Step(a);
        agent.Update({s, a, r.reward, r.state, r.terminated});
        ASSERT_NEAR(Sum(agent.responsibilities()), 1.0, kSumTol);
        for (int i = 0; i < 4; ++i) {
          ASSERT_GE(agent.responsibilities()[i], 0.0);
          ASSERT_GE(agent.likelihoods()[i], 0.0);
          ASSERT_LE(agent.likelihoods()[i], 1.0);
        }
        s = r.state;
      }
    }
    ExpectRowsNormalised(agent, 4, env.num_states());
    for (int i = 0; i < 4; ++i) EXPECT_EQ(agent.V(i, caught), 0.0) << "module " << i;
  }
}

TEST(MmrlAgentTest, ConstructedAgentStartsWithUniformResponsibility) {
  MmrlOptions o;
  o.modules = 5;
  const MmrlAgent agent(o, kCells, 41);
  for (double l : agent.responsibilities()) EXPECT_EQ(l, 0.2);
  for (double l : agent.likelihoods()) EXPECT_EQ(l, 0.0);
}

TEST(MmrlAgentTest, BeginTrialResetsResponsibilityToUniform) {
  MmrlAgent agent(MmrlOptions{}, kCells, 37);
  agent.BeginTrial();
  agent.Update({10, 0, -1.0, 17, false});
  agent.Update({17, 1, -1.0, 24, false});
  const std::vector<double> lambda = Span(agent.responsibilities());
  const auto [lo, hi] = std::minmax_element(lambda.begin(), lambda.end());
  ASSERT_GT(*hi - *lo, 0.01);
  agent.BeginTrial();
  for (double l : agent.responsibilities()) EXPECT_EQ(l, 0.25);
  for (double l : agent.likelihoods()) EXPECT_EQ(l, 0.0);
}

// SPEC 2.3.7: with (nearly) identical F_i, lambda stays uniform. init_floor =
// 1e5 (Validate caps it below 1e6) makes every F row 1/49 up to a relative
// 1e-5, so lambda stays within ~1e-5 of 1/4. The same run with the default
// initialisation moves lambda far from uniform, so the check can fail.
TEST(MmrlAgentTest, IdenticalModelsKeepUniformResponsibility) {
  for (double init_floor : {1e5, 1e-3}) {
    MmrlOptions o;
    o.init_floor = init_floor;
    MmrlAgent agent(o, kCells, 38);
    HuntingEnv env(HuntingOptions{}, 39);
    double max_dev = 0;
    for (int trial = 0; trial < 40; ++trial) {
      int s = env.Reset();
      agent.BeginTrial();
      while (!env.done()) {
        const int a = agent.Act(s);
        const HuntingEnv::StepResult r = env.Step(a);
        agent.Update({s, a, r.reward, r.state, r.terminated});
        for (double l : agent.responsibilities()) max_dev = std::max(max_dev, std::abs(l - 0.25));
        s = r.state;
      }
    }
    if (init_floor > 1) {
      EXPECT_LT(max_dev, 1e-4);
    } else {
      EXPECT_GT(max_dev, 0.1);
    }
  }
}

// eta_f = 1 with one module makes the row one-hot; a later transition to
// another cell has F = 0 exactly, and the epsilon floor of eq 21 keeps the
// posterior finite (log 0 would make it NaN).
TEST(MmrlAgentTest, ZeroPredictionIsFlooredByEpsilon) {
  MmrlOptions o;
  o.modules = 1;
  o.eta_f = 1.0;
  MmrlAgent agent(o, kCells, 40);
  agent.BeginTrial();
  agent.Update({10, 2, -1.0, 17, false});
  EXPECT_EQ(agent.F(0, 10, 2, 17), 1.0);
  EXPECT_EQ(agent.F(0, 10, 2, 18), 0.0);
  agent.Update({10, 2, -1.0, 18, false});
  EXPECT_EQ(agent.likelihoods()[0], 0.0);
  EXPECT_EQ(agent.responsibilities()[0], 1.0);
  EXPECT_EQ(agent.F(0, 10, 2, 18), 1.0);
  double q[kNumActions];
  agent.ActionValues(10, q);
  for (double v : q) EXPECT_TRUE(std::isfinite(v));
}

// F_i(.|s,u) is a scale times a vector (core/hunting/mmrl_discrete.h); the
// same transition learned 200 times at k = eta_f = 0.5 takes the scale below
// kMinRowScale (2^-64) again and again, so the row is folded back to scale 1
// three times: F stays the closed form of eq 21's update,
// F(j) = (1 - k)^m F_0(j) + [j = s'] (1 - (1 - k)^m), and a probability vector.
TEST(MmrlAgentTest, RowUpdatesKeepTheClosedFormAcrossScaleFolds) {
  MmrlOptions o;
  o.modules = 1;  // lambda = 1: k = eta_f
  o.eta_f = 0.5;
  MmrlAgent agent(o, kCells, 42);
  const int s = 10, a = 2, next = 17;
  std::vector<double> f0(kCells);
  for (int j = 0; j < kCells; ++j) f0[j] = agent.F(0, s, a, j);
  agent.BeginTrial();
  double decay = 1;  // (1 - k)^m, exact: a power of two
  for (int m = 1; m <= 200; ++m) {
    agent.Update({s, a, -1.0, next, false});
    decay *= 0.5;
    double sum = 0;
    for (int j = 0; j < kCells; ++j) {
      const double f = agent.F(0, s, a, j);
      sum += f;
      if (j == next) {
        ASSERT_NEAR(f, decay * f0[j] + (1 - decay), kArithTol) << "m = " << m;
      } else {
        ASSERT_NEAR(f, decay * f0[j], kArithTol * decay * f0[j]) << "m = " << m << ", j = " << j;
      }
    }
    ASSERT_NEAR(sum, 1.0, kSumTol) << "m = " << m;
  }
}

TEST(MmrlOptionsTest, ValidateRejectsOutOfRangeValues) {
  EXPECT_EQ(MmrlOptions{}.Validate(), "");
  MmrlOptions o;
  o.modules = 0;
  EXPECT_NE(o.Validate(), "");
  o = MmrlOptions{};
  o.modules = MmrlAgent::kMaxModules + 1;
  EXPECT_NE(o.Validate(), "");
  o = MmrlOptions{};
  o.epsilon = 0;
  EXPECT_NE(o.Validate(), "");
  o = MmrlOptions{};
  o.alpha = 1.5;
  EXPECT_NE(o.Validate(), "");
  CqlOptions c;
  EXPECT_EQ(c.Validate(), "");
  c.sigma = 0;
  EXPECT_NE(c.Validate(), "");
}

}  // namespace
}  // namespace mmrl::hunting
