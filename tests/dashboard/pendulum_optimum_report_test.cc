// Tests of dashboard/pendulum_optimum.h on hand-built report data: which runs
// get an optimum (pendulum runs whose stored configuration resolves, trials up
// to kMaxOptimumTrialTime, optimum_nodes > 0), and that it is the DP's value
// for the stored environment.
#include "dashboard/pendulum_optimum.h"

#include <string>

#include <gtest/gtest.h>

#include "runner/config.h"

namespace mmrl::dashboard {
namespace {

RunInfo PendulumRun(double trial_time) {
  absl::StatusOr<v1::RunSpec> spec = runner::NewRunSpec("pendulum", "actor-critic");
  EXPECT_TRUE(spec.ok());
  spec->set_trials(1);
  EXPECT_TRUE(runner::ApplyOverride(&*spec, "trial_time", std::to_string(trial_time)).ok());
  EXPECT_TRUE(runner::Resolve(&*spec).ok());
  RunInfo r;
  r.experiment = "pendulum";
  r.agent = "actor-critic";
  r.config_json = runner::ToJson(*spec);
  return r;
}

TEST(PendulumOptimumReportTest, SolvesTheStoredEnvironmentWithinItsBounds) {
  ReportData data;
  data.runs = {PendulumRun(2), PendulumRun(kMaxOptimumTrialTime + 1), RunInfo{}};
  data.runs[2].experiment = "hunting";
  EXPECT_FALSE(PendulumOptimumOf(data, 0, 0)) << "optimum_nodes 0: none";
  data.optimum_nodes = 16;
  const std::optional<TaskOptimum> o = PendulumOptimumOf(data, 0, 0);
  ASSERT_TRUE(o);
  EXPECT_EQ(o->trial_time, 2);
  pendulum::PendulumOptions env;  // the actor-critic's task: the defaults, R = 0.1
  env.trial_time = 2;
  pendulum::OptimumGrid grid;
  grid.theta_nodes = 16;
  grid.omega_nodes = 17;
  grid.torque_levels = 11;
  EXPECT_EQ(o->result.j, pendulum::SolveOptimum(env, 0, grid).j);
  EXPECT_FALSE(PendulumOptimumOf(data, 1, 0)) << "a trial past kMaxOptimumTrialTime";
  EXPECT_FALSE(PendulumOptimumOf(data, 2, 0)) << "not a pendulum run";
  EXPECT_FALSE(PendulumOptimumOf(data, 3, 0)) << "no such run";
  EXPECT_EQ(OptimumContext(data, 1, 0), "");
  EXPECT_NE(OptimumContext(data, 0, 0).find("task optimum {1, 1}: J "), std::string::npos);
}

}  // namespace
}  // namespace mmrl::dashboard
