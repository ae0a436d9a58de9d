// SPEC 8's checks (checks/) on hand-made inputs: the rules the report and the
// experiment tests share, each once held and once not.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "checks/mlqc_model.h"
#include "checks/spec8.h"
#include "core/hunting/hunting_env.h"
#include "core/pendulum/mlqc_snapshot.h"

namespace mmrl::checks {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

TEST(Spec8Test, LearningTrialStartsThreeConsecutiveSuccesses) {
  EXPECT_EQ(LearningTrial(std::vector<double>{12, 3, 11, 10, 12, 0}), 3);
  EXPECT_TRUE(std::isinf(LearningTrial(std::vector<double>{12, 12, 3, 12, 12, kNaN, 12})));
  EXPECT_TRUE(std::isinf(LearningTrial(std::vector<double>{})));
}

TEST(Spec8Test, SuccessFractionSkipsMissingTrialsAndOtherConditions) {
  const std::vector<double> up = {12, 3, kNaN, 15, 9.99};
  EXPECT_DOUBLE_EQ(SuccessFraction(up, 1, 5), 2.0 / 4);
  EXPECT_DOUBLE_EQ(SuccessFraction(up, 2, 3), 0.0);
  EXPECT_TRUE(std::isnan(SuccessFraction(up, 3, 3)));
  const std::vector<int> condition = {0, 1, 0, 1, 1};
  EXPECT_DOUBLE_EQ(SuccessFraction(up, 1, 5, condition, 1), 1.0 / 3);
  EXPECT_DOUBLE_EQ(SuccessFraction(up, 1, 5, condition, 0), 1.0);
}

TEST(Spec8Test, Figure8SplitCoverageAndB) {
  const SignSplit two_two = SplitOfA21(std::vector<double>{-9, 8, -1, 1});
  EXPECT_TRUE(two_two.both_sides());
  EXPECT_TRUE(two_two.two_two());
  const SignSplit one_side = SplitOfA21(std::vector<double>{-9, -8, -1, -1});
  EXPECT_FALSE(one_side.both_sides());
  EXPECT_FALSE(one_side.two_two());
  EXPECT_TRUE(CoverageOfA21(std::vector<double>{-9.8, 9.8, -0.98, 0.98}).ok());
  const RegimeCoverage short_only = CoverageOfA21(std::vector<double>{-9.8, 9.8, -5, 5});
  EXPECT_FALSE(short_only.ok());
  EXPECT_EQ(short_only.missing(), "long bottom, long top");
  EXPECT_TRUE(BNotCollapsed(0.5));
  EXPECT_FALSE(BNotCollapsed(0.02));
}

TEST(Spec8Test, Figure3MapsOfTheNorthEastModule) {
  const int kind = 0;  // prey move (1, 1)
  std::vector<double> f(hunting::kCells, 0.0);
  f[hunting::CellIndex(3, 2)] = 0.95;
  EXPECT_TRUE(CheckPredictionMap(kind, f).ok());
  f[hunting::CellIndex(3, 2)] = 0.6;
  EXPECT_TRUE(CheckPredictionMap(kind, f).at_expected);
  EXPECT_FALSE(CheckPredictionMap(kind, f).ok());
  // V highest on the five one-step cells h - p: (-1,-1), (-1,0), (0,-1), (-2,-1), (-1,-2).
  std::vector<double> v(hunting::kCells, 0.0);
  for (const auto& [dx, dy] : {std::pair{-1, -1}, {-1, 0}, {0, -1}, {-2, -1}, {-1, -2}})
    v[hunting::CellIndex(dx, dy)] = 1.0;
  EXPECT_TRUE(CheckValueMap(kind, v).ok());
  v[hunting::CellIndex(3, 3)] = 2.0;
  const ValueTop5 off = CheckValueMap(kind, v);
  EXPECT_EQ(off.one_step, 4);
  EXPECT_FALSE(off.top1_one_step);
  EXPECT_FALSE(off.ok());
}

// A model snapshot in core's layout (core/pendulum/mlqc_snapshot.h).
std::vector<double> Snapshot(double theta_c, double a21, double w_t, double w_tt, double w_TT,
                             double p01, double p11) {
  namespace mm = pendulum::mlqc_model;
  std::vector<double> s(mm::kLength, 0.0);
  s[mm::kThetaC] = theta_c;
  s[mm::kA21] = a21;
  s[mm::kA22] = -0.1;
  s[mm::kB] = 1;
  s[mm::kWr + 1] = w_t;  // psi = (1, t, w, t^2, t w, w^2, T^2)
  s[mm::kWr + 3] = w_tt;
  s[mm::kWr + 6] = w_TT;
  s[mm::kCtrlValid] = 1;
  s[mm::kP01] = p01;
  s[mm::kP11] = p11;
  return s;
}

TEST(MlqcModelTest, ControlCostFromTheConfigurationUnlessLearned) {
  const std::vector<double> s = Snapshot(0, -9.8, 0, 0.5, -0.025, -0.0178, -0.0659);
  EXPECT_DOUBLE_EQ(ReadModuleModel(0, s, {0.1, false})->R, 0.1);
  EXPECT_DOUBLE_EQ(ReadModuleModel(0, s, {0.1, true})->R, 0.05);  // -2 w_TT
  EXPECT_DOUBLE_EQ(ReadModuleModel(0, s, {0, false})->R, 0.05);   // not stored: -2 w_TT
  std::vector<double> short_snapshot = s;
  short_snapshot.pop_back();
  EXPECT_FALSE(ReadModuleModel(0, short_snapshot, {0.1, false}).has_value());
}

TEST(MlqcModelTest, Figure5BandNeedsABottomAndATop) {
  const ControlCost cost{0.05, false};
  const ModuleModel bottom =
      *ReadModuleModel(0, Snapshot(0, -7, 0, 0.5, -0.025, -0.0178, -0.0659), cost);
  const ModuleModel top =
      *ReadModuleModel(1, Snapshot(kPi, 7.5, 0, -0.5, -0.025, 1.69, 0.52), cost);
  const ModuleModel weak_top =
      *ReadModuleModel(1, Snapshot(kPi, 3, 0, -0.5, -0.025, 1.69, 0.52), cost);
  EXPECT_TRUE(IsBottomModule(bottom));
  EXPECT_TRUE(IsTopModule(top, 0.75));
  EXPECT_NEAR(PeakOffPi(top), 0, 1e-12);
  EXPECT_FALSE(IsTopModule(weak_top, 0.75));
  const Figure5Seed ok = CheckFigure5(std::vector<ModuleModel>{top, bottom}, 0.75);
  EXPECT_TRUE(ok.ok);
  EXPECT_EQ(ok.lowest, 1);
  EXPECT_EQ(ok.highest, 0);
  const Figure5Seed no_top = CheckFigure5(std::vector<ModuleModel>{bottom, weak_top}, 0.75);
  EXPECT_FALSE(no_top.ok);
  EXPECT_EQ(no_top.bottom, 1);
  EXPECT_EQ(no_top.top, 0);
}

}  // namespace
}  // namespace mmrl::checks
