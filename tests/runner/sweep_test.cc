#include "runner/sweep.h"

#include <map>
#include <set>

#include <gtest/gtest.h>

#include "core/pendulum/mlqc.h"
#include "runner/config.h"
#include "runner/execute.h"
#include "runner/options_codec.h"

namespace mmrl::runner {
namespace {

std::string Study(const std::string& body) {
  return R"({"name": "t", "studies": [{"experiment": "hunting", )" + body + "}]}";
}

absl::StatusOr<std::vector<ExpandedRun>> Expand(const std::string& json) {
  auto sweep = ParseSweepJson(json);
  if (!sweep.ok()) return sweep.status();
  return ExpandSweep(*sweep);
}

// pendulum::Figure8Mlqc (the benches' and tests' Figure 8 MLQC) is what
// sweeps/figure8.json's mlqc runs resolve to, field by field it sets.
TEST(SweepTest, Figure8MlqcIsTheFigure8FilesMlqc) {
  auto sweep = ReadSweepFile(std::string(MMRL_SOURCE_DIR) + "/sweeps/figure8.json");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  auto runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  const pendulum::MlqcOptions want = pendulum::Figure8Mlqc();
  int checked = 0;
  for (const ExpandedRun& r : *runs) {
    if (r.spec.agent() != "mlqc") continue;
    const pendulum::MlqcOptions got = FromProto<pendulum::MlqcOptions>(r.spec.mlqc());
    EXPECT_EQ(got.modules, want.modules);
    EXPECT_EQ(got.learn_b, want.learn_b);
    EXPECT_EQ(got.torque_noise, want.torque_noise);
    EXPECT_EQ(got.torque_scale, want.torque_scale);
    EXPECT_EQ(got.sigma0, want.sigma0);
    EXPECT_EQ(got.anneal_eta, want.anneal_eta);
    EXPECT_EQ(got.dyn_rule, want.dyn_rule);
    EXPECT_EQ(got.forget_time, want.forget_time);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

// Flat Q, CQ-L, MMRL and the oracle-q context, 10 seeds each.
TEST(SweepTest, Figure2FileExpandsToFortyResolvedRuns) {
  auto sweep = ReadSweepFile(std::string(MMRL_SOURCE_DIR) + "/sweeps/figure2.json");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  auto runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  ASSERT_EQ(runs->size(), 40u);
  std::set<std::string> keys;
  std::map<std::string, std::set<uint64_t>> seeds;
  for (const ExpandedRun& r : *runs) {
    keys.insert(r.run_key);
    seeds[r.spec.agent()].insert(r.spec.seed());
    EXPECT_EQ(r.spec.trials(), 5000);
    EXPECT_TRUE(r.spec.hunting().has_catch_rule()) << "not resolved";
  }
  EXPECT_EQ(keys.size(), 40u);
  EXPECT_EQ(seeds.size(), 4u);
  for (const auto& [agent, s] : seeds) {
    EXPECT_EQ(s, (std::set<uint64_t>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10})) << agent;
  }
  EXPECT_EQ(runs->front().run_key, "hunting/flat-q/trials=5000/seed=1");
}

TEST(SweepTest, GridIsACartesianProductWithCanonicalKeys) {
  auto runs = Expand(Study(R"("agents": [{"agent": "mmrl",
      "grid": [{"key": "eta_f", "values": [0.1, 0.2]}]}],
      "grid": [{"key": "env.catch_rule", "values": ["simultaneous", "HUNTER_FIRST", "hunter_first_any"]}],
      "set": {"alpha": 0.7}, "seeds": 2, "trials": 5)"));
  ASSERT_TRUE(runs.ok()) << runs.status();
  ASSERT_EQ(runs->size(), 3u * 2u * 2u);
  std::set<std::string> keys;
  for (const ExpandedRun& r : *runs) {
    keys.insert(r.run_key);
    EXPECT_EQ(r.spec.mmrl().alpha(), 0.7);
  }
  EXPECT_EQ(keys.size(), 12u);
  EXPECT_TRUE(keys.count(
      "hunting/mmrl/alpha=0.69999999999999996/catch_rule=hunter_first/eta_f=0.10000000000000001/"
      "trials=5/seed=2"));
  // The same points written in another order give the same keys.
  auto again = Expand(Study(R"("agents": [{"agent": "mmrl",
      "grid": [{"key": "catch_rule", "values": ["hunter_first_any", "simultaneous", "hunter_first"]}]}],
      "grid": [{"key": "eta_f", "values": [0.2, 0.1]}],
      "set": {"agent.alpha": 0.7}, "seeds": 2, "trials": 5)"));
  ASSERT_TRUE(again.ok()) << again.status();
  std::set<std::string> keys2;
  for (const ExpandedRun& r : *again) keys2.insert(r.run_key);
  EXPECT_EQ(keys, keys2);
}

TEST(SweepTest, BadSweepsAreRejectedWithTheFieldNamed) {
  struct Case {
    std::string json, message;
  } cases[] = {
      {"{", "not a valid sweep"},
      {R"({"name": "t", "studys": []})", "studys"},
      {Study(R"("agents": [{"agent": "mmrl"}], "seeds": -3, "trials": 5)"), "studies[0].seeds"},
      {Study(R"("agents": [{"agent": "mmrl"}], "seeds": 2, "trials": 0)"), "studies[0].trials"},
      {Study(R"("agents": [{"agent": "mmrl"}], "seeds": "many", "trials": 5)"), "seeds"},
      {Study(R"("agents": [{"agent": "dqn"}], "seeds": 2, "trials": 5)"), "unknown agent 'dqn'"},
      {Study(R"("agents": [], "seeds": 2, "trials": 5)"), "studies[0].agents"},
      {Study(R"("agents": [{"agent": "mmrl", "set": {"eta_q": 1}}], "seeds": 2, "trials": 5)"),
       "unknown parameter 'eta_q'"},
      {Study(R"("agents": [{"agent": "mmrl", "set": {"eta_f": [1]}}], "seeds": 2, "trials": 5)"),
       "a number, a string or a boolean"},
      {Study(
           R"("agents": [{"agent": "mmrl", "grid": [{"key": "eta_f", "values": ["x"]}]}], "seeds": 1, "trials": 5)"),
       "bad value 'x'"},
      {Study(
           R"("agents": [{"agent": "mmrl", "grid": [{"key": "eta_f", "values": [0]}]}], "seeds": 1, "trials": 5)"),
       "eta_f must be in (0, 1]"},
      {Study(
           R"("agents": [{"agent": "mmrl", "grid": [{"key": "eta_f", "values": []}]}], "seeds": 1, "trials": 5)"),
       "at least one value"},
      {Study(R"("agents": [{"agent": "mmrl"}, {"agent": "mmrl"}], "seeds": 1, "trials": 5)"),
       "twice"},
      {Study(
           R"("agents": [{"agent": "mmrl", "grid": [{"key": "eta_f", "values": [0.1]}, {"key": "agent.eta_f", "values": [0.2]}]}], "seeds": 1, "trials": 5)"),
       "two axes"},
      {R"({"name": "bad name!", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}], "seeds": 1, "trials": 5}]})",
       "not a valid sweep name"},
      {R"({"name": "t"})", "at least one study"},
      {R"({"name": "t", "studies": [{"experiment": "maze", "agents": [{"agent": "mmrl"}], "seeds": 1, "trials": 5}]})",
       "unknown experiment 'maze'"},
  };
  for (const Case& c : cases) {
    auto runs = Expand(c.json);
    ASSERT_FALSE(runs.ok()) << c.json;
    EXPECT_TRUE(absl::IsInvalidArgument(runs.status())) << runs.status();
    EXPECT_NE(runs.status().message().find(c.message), std::string::npos)
        << "expected '" << c.message << "' in: " << runs.status().message();
  }
}

TEST(SweepTest, MissingFileIsNamed) {
  auto sweep = ReadSweepFile("/nonexistent/sweep.json");
  ASSERT_FALSE(sweep.ok());
  EXPECT_NE(sweep.status().message().find("/nonexistent/sweep.json"), std::string::npos);
}

TEST(SweepTest, SweepRunEqualsTheSameRunBuiltByHand) {
  auto runs = Expand(
      Study(R"("agents": [{"agent": "mmrl", "set": {"eta_f": 0.1}}], "seeds": 3, "trials": 40)"));
  ASSERT_TRUE(runs.ok()) << runs.status();
  const ExpandedRun& third = runs->back();
  auto by_hand = NewRunSpec("hunting", "mmrl");
  by_hand->set_seed(3);
  by_hand->set_trials(40);
  ASSERT_TRUE(ApplyOverride(&*by_hand, "eta_f", "0.1").ok());
  ASSERT_TRUE(Resolve(&*by_hand).ok());
  auto a = ExecuteRun(third.spec);
  auto b = ExecuteRun(*by_hand);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->trials.size(), b->trials.size());
  for (size_t t = 0; t < a->trials.size(); ++t) {
    EXPECT_EQ(a->trials[t].steps, b->trials[t].steps);
    EXPECT_EQ(a->trials[t].reward, b->trials[t].reward);
    EXPECT_EQ(a->trials[t].responsibility, b->trials[t].responsibility);
  }
}

TEST(SweepTest, CanonicalJsonIgnoresFormatting) {
  auto a = ParseSweepJson(Study(R"("agents": [{"agent": "mmrl"}], "seeds": 1, "trials": 5)"));
  auto b = ParseSweepJson(
      "{\n  \"studies\": [ { \"trials\": 5, \"seeds\": 1, \"agents\": [{\"agent\":\"mmrl\"}],"
      " \"experiment\": \"hunting\" } ],\n \"name\": \"t\" }");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(CanonicalSweepJson(*a), CanonicalSweepJson(*b));
}

}  // namespace
}  // namespace mmrl::runner
