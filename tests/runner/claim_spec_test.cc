#include "runner/claim_spec.h"

#include <gtest/gtest.h>

#include "runner/sweep.h"

namespace mmrl::runner {
namespace {

// A hunting study of flat-q and mmrl (2 and 4 modules), 3 seeds, with one claim.
std::string HuntingSweep(const std::string& claims, const std::string& extra = "") {
  return R"({"name": "c", )" + extra + R"("studies": [{"experiment": "hunting",
    "agents": [{"agent": "flat-q"},
               {"agent": "mmrl", "grid": [{"key": "modules", "values": [2, 4]}]}],
    "seeds": 3, "trials": 50}], "claims": [)" +
         claims + "]}";
}

absl::Status Plan(const std::string& json) {
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(json);
  if (!sweep.ok()) return sweep.status();
  return ExpandSweep(*sweep).status();
}

void ExpectInvalid(const std::string& json, const std::string& field) {
  const absl::Status s = Plan(json);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_EQ(std::string(s.message()).rfind(field, 0), 0u) << "want '" << field << "...', got " << s;
}

constexpr char kBetter[] = R"({"name": "mmrl4-beats-flat", "statistic": {"kind": "FINAL"},
    "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "arm_b": {"agent": "flat-q"},
    "relation": "BETTER", "source": "Fig. 2"})";

TEST(ClaimSpecTest, ValidClaimsPlan) {
  EXPECT_TRUE(Plan(HuntingSweep(kBetter)).ok()) << Plan(HuntingSweep(kBetter));
  EXPECT_TRUE(Plan(HuntingSweep(R"({"name": "rate", "statistic": {"kind": "SUCCESS"},
      "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST", "threshold": 0.5})"))
                  .ok());
  EXPECT_TRUE(Plan(HuntingSweep(R"({"name": "mean", "statistic": {"kind": "TRIAL_METRIC",
      "metric": "steps", "first_trial": 1, "last_trial": 10},
      "arm_a": {"agent": "flat-q"}, "relation": "AT_MOST", "threshold": 50})"))
                  .ok());
}

TEST(ClaimSpecTest, MapsRelationsOntoStatsMethods) {
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(HuntingSweep(kBetter));
  ASSERT_TRUE(sweep.ok());
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  absl::StatusOr<stats::Claim> c = ToStatsClaim(sweep->claims(0), runs->front().spec, "claims[0]");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->method, stats::Method::kSign);
  EXPECT_EQ(c->relation, stats::Relation::kBetter);
  EXPECT_FALSE(c->higher_is_better);  // hunting steps: fewer is better
  EXPECT_DOUBLE_EQ(c->alpha, kDefaultClaimAlpha);

  v1::Claim nw = sweep->claims(0);
  nw.set_relation(v1::Claim::NOT_WORSE);
  nw.set_margin(1.5);
  c = ToStatsClaim(nw, runs->front().spec, "claims[0]");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->method, stats::Method::kMeanDifference);
  EXPECT_EQ(c->relation, stats::Relation::kNotWorse);
  EXPECT_DOUBLE_EQ(c->lo, 0);
  EXPECT_DOUBLE_EQ(c->hi, 100);  // hunting max_steps
}

TEST(ClaimSpecTest, UnknownMetricIsRefused) {
  ExpectInvalid(HuntingSweep(R"({"name": "m", "statistic": {"kind": "TRIAL_METRIC",
      "metric": "stepz", "lo": 0, "hi": 1}, "arm_a": {"agent": "flat-q"}, "relation": "AT_MOST",
      "threshold": 0.5})"),
                "claims[0].statistic.metric: unknown metric 'stepz'");
}

TEST(ClaimSpecTest, PendulumScalarIsAKnownMetric) {
  const std::string sweep = R"({"name": "p", "studies": [{"experiment": "pendulum",
      "agents": [{"agent": "actor-critic"}], "seeds": 2, "trials": 5}], "claims": [{"name": "u",
      "statistic": {"kind": "TRIAL_METRIC", "metric": "at_rest_bottom", "lo": 0, "hi": 1},
      "arm_a": {"agent": "actor-critic"}, "relation": "AT_MOST", "threshold": 0.5}]})";
  EXPECT_TRUE(Plan(sweep).ok()) << Plan(sweep);
}

TEST(ClaimSpecTest, ArmThatSelectsNoRunIsRefused) {
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "cql"}, "arm_b": {"agent": "flat-q"}, "relation": "BETTER"})"),
                "claims[0].arm_a: selects no run of the sweep");
  ExpectInvalid(
      HuntingSweep(std::string(kBetter) + R"(, {"name": "y", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "flat-q"}, "arm_b": {"agent": "mmrl", "where": {"modules": 8}},
      "relation": "BETTER"})"),
      "claims[1].arm_b: selects no run of the sweep");
}

TEST(ClaimSpecTest, ArmWithTwoRunsPerSeedIsRefused) {
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "mmrl"}, "arm_b": {"agent": "flat-q"}, "relation": "BETTER"})"),
                "claims[0].arm_a: selects two runs of seed 1");
}

TEST(ClaimSpecTest, AlphaOutsideTheUnitIntervalIsRefused) {
  for (const char* alpha : {"0", "1", "-0.1", "1.5"}) {
    ExpectInvalid(HuntingSweep(R"({"name": "r", "statistic": {"kind": "SUCCESS"},
        "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST", "threshold": 0.5, "alpha": )" +
                               std::string(alpha) + "}"),
                  "claims[0].alpha: must be in (0, 1)");
  }
  ExpectInvalid(HuntingSweep(kBetter, R"("claims_alpha": 1, )"), "claims_alpha: must be in (0, 1)");
}

TEST(ClaimSpecTest, MarginOfTheWrongSignIsRefused) {
  for (const char* margin : {"-1", "0"}) {
    ExpectInvalid(HuntingSweep(R"({"name": "nw", "statistic": {"kind": "FINAL"},
        "arm_a": {"agent": "mmrl", "where": {"modules": 2}}, "arm_b": {"agent": "flat-q"},
        "relation": "NOT_WORSE", "margin": )" +
                               std::string(margin) + "}"),
                  "claims[0].margin: must be > 0");
  }
  ExpectInvalid(HuntingSweep(R"({"name": "b", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "mmrl", "where": {"modules": 2}}, "arm_b": {"agent": "flat-q"},
      "relation": "BETTER", "margin": 1})"),
                "claims[0].margin: BETTER takes no margin");
}

TEST(ClaimSpecTest, OtherMistakesNameTheirField) {
  // A mean claim on pendulum reward needs its bounds.
  ExpectInvalid(R"({"name": "p", "studies": [{"experiment": "pendulum",
      "agents": [{"agent": "actor-critic"}], "seeds": 2, "trials": 5}], "claims": [{"name": "u",
      "statistic": {"kind": "FINAL"}, "arm_a": {}, "relation": "AT_LEAST", "threshold": 1}]})",
                "claims[0].statistic.lo");
  ExpectInvalid(HuntingSweep(R"({"name": "t", "statistic": {"kind": "TRIALS_TO_CRITERION"},
      "arm_a": {"agent": "flat-q"}, "relation": "AT_MOST", "threshold": 10})"),
                "claims[0].relation");
  ExpectInvalid(HuntingSweep(R"({"name": "r", "statistic": {"kind": "SUCCESS"},
      "arm_a": {"agent": "flat-q"}, "arm_b": {"agent": "flat-q"}, "relation": "AT_LEAST",
      "threshold": 0.5})"),
                "claims[0].arm_b");
  ExpectInvalid(HuntingSweep(R"({"name": "r", "statistic": {"kind": "SUCCESS"},
      "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST", "threshold": 1.5})"),
                "claims[0].threshold");
  ExpectInvalid(HuntingSweep(std::string(kBetter) + ", " + kBetter), "claims[1].name");
  ExpectInvalid(HuntingSweep(R"({"name": "w", "statistic": {"kind": "TRIAL_METRIC",
      "metric": "steps", "last_trial": 51}, "arm_a": {"agent": "flat-q"}, "relation": "AT_MOST",
      "threshold": 5})"),
                "claims[0].statistic.last_trial");
}

// Statistic kind CHECK: a figure check registered by name.
TEST(ClaimSpecTest, RegisteredCheckPlansAndMapsOntoItsMethod) {
  const std::string rate = R"({"name": "spec", "statistic": {"kind": "CHECK",
      "check": "hunting-specialised"}, "arm_a": {"agent": "mmrl", "where": {"modules": 4}},
      "relation": "AT_LEAST", "threshold": 0.8})";
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(HuntingSweep(rate));
  ASSERT_TRUE(sweep.ok());
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  absl::StatusOr<stats::Claim> c = ToStatsClaim(sweep->claims(0), runs->back().spec, "claims[0]");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->method, stats::Method::kRate);  // a 0/1 check is a rate
  // A share in [0, 1] is a bounded mean, by betting, on [0, 1].
  v1::Claim share = sweep->claims(0);
  share.mutable_statistic()->set_check("fig3-value");
  c = ToStatsClaim(share, runs->back().spec, "claims[0]");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->method, stats::Method::kBettingMean);
  EXPECT_DOUBLE_EQ(c->lo, 0);
  EXPECT_DOUBLE_EQ(c->hi, 1);
  for (const RunCheckInfo& info : RunChecks()) {
    EXPECT_EQ(FindRunCheck(info.name), &info);
    EXPECT_TRUE(std::string(info.experiment) == "hunting" ||
                std::string(info.experiment) == "pendulum")
        << info.name;
  }
  EXPECT_EQ(FindRunCheck("fig9"), nullptr);
}

TEST(ClaimSpecTest, UnknownCheckIsRefusedWithTheKnownNames) {
  const absl::Status s = Plan(HuntingSweep(R"({"name": "x", "statistic": {"kind": "CHECK",
      "check": "fig9-band"}, "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST",
      "threshold": 0.5})"));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      std::string(s.message()).rfind("claims[0].statistic.check: unknown check 'fig9-band'", 0), 0u)
      << s;
  for (const RunCheckInfo& info : RunChecks()) {
    EXPECT_NE(s.message().find(info.name), std::string::npos) << info.name << ": " << s;
  }
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "CHECK"},
      "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST", "threshold": 0.5})"),
                "claims[0].statistic.check: missing");
  // A pendulum check on hunting runs.
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "CHECK",
      "check": "fig5-band"}, "arm_a": {"agent": "flat-q"}, "relation": "AT_LEAST",
      "threshold": 0.5})"),
                "claims[0].statistic.check: 'fig5-band' reads pendulum runs");
  // A check name on another kind.
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "FINAL",
      "check": "fig3-value"}, "arm_a": {"agent": "flat-q"}, "relation": "AT_MOST",
      "threshold": 50})"),
                "claims[0].statistic.check: belongs to kind CHECK only");
  // A check that is no 0/1 value nor a share needs its bounds.
  ExpectInvalid(R"({"name": "p", "studies": [{"experiment": "pendulum", "agents": [{"agent":
      "mlqc"}], "set": {"switch_trial": 5, "modules": 4}, "seeds": 2, "trials": 10}],
      "claims": [{"name": "r", "statistic": {"kind": "CHECK", "check": "fig8-short-reward-late"},
      "arm_a": {"agent": "mlqc"}, "relation": "AT_LEAST", "threshold": 0.2}]})",
                "claims[0].statistic.lo");
}

TEST(ClaimSpecTest, AScaleBelongsToSignRelationsAndIsPositive) {
  const std::string scaled = R"({"name": "far", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "arm_b": {"agent": "flat-q"},
      "relation": "BETTER", "a_scale": 2})";
  EXPECT_TRUE(Plan(HuntingSweep(scaled)).ok()) << Plan(HuntingSweep(scaled));
  std::string zero = scaled;
  zero.replace(zero.find("\"a_scale\": 2"), 12, "\"a_scale\": 0");
  ExpectInvalid(HuntingSweep(zero), "claims[0].a_scale: must be > 0");
  std::string negative = scaled;
  negative.replace(negative.find("\"a_scale\": 2"), 12, "\"a_scale\": -1");
  ExpectInvalid(HuntingSweep(negative), "claims[0].a_scale: must be > 0");
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "flat-q"}, "relation": "AT_MOST", "threshold": 50, "a_scale": 2})"),
                "claims[0].a_scale: AT_MOST takes no a_scale");
  ExpectInvalid(HuntingSweep(R"({"name": "x", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "mmrl", "where": {"modules": 4}}, "arm_b": {"agent": "flat-q"},
      "relation": "NOT_WORSE", "margin": 1, "a_scale": 2})"),
                "claims[0].a_scale: NOT_WORSE takes no a_scale");
}

TEST(ClaimSpecTest, NotBetterIsTheSignComplementOfBetter) {
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(HuntingSweep(R"({"name": "nb",
      "statistic": {"kind": "FINAL"}, "arm_a": {"agent": "mmrl", "where": {"modules": 2}},
      "arm_b": {"agent": "flat-q"}, "relation": "NOT_BETTER", "a_scale": 1.5})"));
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
  ASSERT_TRUE(runs.ok()) << runs.status();
  absl::StatusOr<stats::Claim> c = ToStatsClaim(sweep->claims(0), runs->back().spec, "claims[0]");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->relation, stats::Relation::kNotBetter);
  EXPECT_EQ(c->method, stats::Method::kSign);
  EXPECT_DOUBLE_EQ(AScale(sweep->claims(0)), 1.5);
  EXPECT_DOUBLE_EQ(AScale(v1::Claim()), 1.0);
  ExpectInvalid(HuntingSweep(R"({"name": "nb", "statistic": {"kind": "FINAL"},
      "arm_a": {"agent": "flat-q"}, "relation": "NOT_BETTER"})"),
                "claims[0].arm_b: NOT_BETTER compares two arms");
}

TEST(ClaimSpecTest, ArmSelectsByTrials) {
  // Two studies of one agent that differ only in length: `trials` tells them apart.
  const auto sweep = [](const std::string& arm_a) {
    return R"({"name": "t", "studies": [
      {"experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 20},
      {"experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 40}],
      "claims": [{"name": "c", "statistic": {"kind": "FINAL"}, "arm_a": )" +
           arm_a + R"(, "arm_b": {"agent": "flat-q", "trials": 20}, "relation": "BETTER"}]})";
  };
  EXPECT_TRUE(Plan(sweep(R"({"agent": "flat-q", "trials": 40})")).ok())
      << Plan(sweep(R"({"agent": "flat-q", "trials": 40})"));
  ExpectInvalid(sweep(R"({"agent": "flat-q"})"), "claims[0].arm_a: selects two runs of seed 1");
  ExpectInvalid(sweep(R"({"agent": "flat-q", "trials": 30})"),
                "claims[0].arm_a: selects no run of the sweep");
}

}  // namespace
}  // namespace mmrl::runner
