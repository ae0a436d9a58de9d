#include "bench/synthetic_store.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/status_macros.h"
#include "core/hunting/hunting_env.h"
#include "core/util/rng.h"
#include "runner/config.h"
#include "server/store/results_store.h"
#include "server/store/sweep_plan.h"

namespace mmrl::bench {
namespace {

using hunting::CellIndex;
using hunting::kCells;
using hunting::kNumPreyKinds;

struct Arm {
  std::string agent;
  std::string param;  // swept parameter
  double floor;       // final mean steps
  double tau;         // learning time constant, trials
  bool modular;
};

const Arm kArms[] = {{"flat-q", "eta", 21.0, 300, false},
                     {"cql", "eta", 14.0, 400, true},
                     {"mmrl", "eta_f", 4.3, 60, true}};

absl::StatusOr<std::string> ResolvedConfig(const std::string& agent, const std::string& param,
                                           const std::string& value, uint64_t seed, int trials,
                                           const std::string& experiment = "hunting") {
  MMRL_ASSIGN_OR_RETURN(v1::RunSpec spec, runner::NewRunSpec(experiment, agent));
  if (!param.empty()) MMRL_RETURN_IF_ERROR(runner::ApplyOverride(&spec, param, value));
  spec.set_seed(seed);
  spec.set_trials(trials);
  MMRL_RETURN_IF_ERROR(runner::Resolve(&spec));
  return runner::ToJson(spec);
}

std::string ParamValue(int i) { return absl::StrFormat("%g", 0.05 * (i + 1)); }

// A hunting run's results, drawn from the arm's curve model.
RunResult HuntingResult(const Arm& arm, int value_index, int values, int trials, uint64_t seed) {
  Rng rng(DeriveSeed(seed, 77));
  RunResult result;
  result.trials.resize(static_cast<size_t>(trials));
  const double shift = values > 1 ? 0.25 * (value_index - 0.5 * (values - 1)) / values : 0.0;
  const double floor = arm.floor * (1.0 + shift);
  // Module i specialises in kind perm[i]; one run in ten has two modules on one kind.
  std::vector<int> perm = {0, 1, 2, 3};
  for (int i = 3; i > 0; --i) std::swap(perm[i], perm[rng.UniformInt(i + 1)]);
  if (rng.UniformInt(10) == 0) perm[3] = perm[2];
  for (int t = 1; t <= trials; ++t) {
    TrialMetrics& m = result.trials[t - 1];
    m.trial = t;
    const double mean = floor + (40.0 - floor) * std::exp(-t / arm.tau);
    m.steps = std::clamp(static_cast<int>(std::lround(mean * (0.4 + 1.2 * rng.Uniform()))), 1, 100);
    m.terminated = m.steps < 100;
    m.reward = m.terminated ? 10.0 - (m.steps - 1) : -100.0;
    m.condition = static_cast<int>(rng.UniformInt(kNumPreyKinds));
    if (arm.modular) {
      m.responsibility.resize(4);
      m.likelihood.resize(4);
      for (int i = 0; i < 4; ++i) {
        const bool own = perm[i] == m.condition;
        m.responsibility[i] = own ? 0.9 : 0.1 / 3;
        m.likelihood[i] = (own ? 0.9 : 0.1) + 0.05 * rng.Uniform();
      }
    }
  }
  if (arm.agent == "mmrl") {
    for (int i = 0; i < 4; ++i) {
      const hunting::Move p = hunting::kPreyMoves[perm[i]];
      ModuleSnapshot value{trials, i, "value", std::vector<double>(kCells, 0.0)};
      ModuleSnapshot pred{trials, i, "prediction", std::vector<double>(kCells, 0.02 / 48)};
      for (int c = 0; c < kCells; ++c) value.values[c] = -2.0 + 0.1 * rng.Uniform();
      for (const hunting::Move& h : hunting::kActions) {
        value.values[CellIndex(h.dx - p.dx, h.dy - p.dy)] = 10.0;
      }
      value.values[0] = 0;
      pred.values[CellIndex(2 + p.dx, 1 + p.dy)] = 0.98;
      result.snapshots.push_back(std::move(value));
      result.snapshots.push_back(std::move(pred));
    }
  }
  return result;
}

// `v` as it reads back from its decimal text with `digits` decimals (the
// values of the synthetic pendulum runs are given to that precision).
double Decimal(double v, int digits) {
  return std::strtod(absl::StrFormat("%.*f", digits, v).c_str(), nullptr);
}

constexpr const char* kPendulumAgents[] = {"mlqc", "mlqc", "mlqc", "actor-critic"};
constexpr int kPendulumModules[] = {2, 4, 8, 0};

// Pendulum run r (0-based) of the synthetic sweep, planned.
absl::StatusOr<store::PlannedRun> PendulumPlan(int r, const SyntheticOptions& options) {
  const int arm = r % 4;
  const int seed = r / 4 + 1;
  store::PlannedRun p;
  p.experiment = "pendulum";
  p.agent = kPendulumAgents[arm];
  p.seed = static_cast<uint64_t>(seed);
  p.trials = options.pendulum_trials;
  const int modules = kPendulumModules[arm];
  p.run_key = modules > 0 ? absl::StrFormat("pendulum/%s/modules=%d/trials=%d/seed=%d", p.agent,
                                            modules, options.pendulum_trials, seed)
                          : absl::StrFormat("pendulum/%s/trials=%d/seed=%d", p.agent,
                                            options.pendulum_trials, seed);
  MMRL_ASSIGN_OR_RETURN(
      p.config_json, ResolvedConfig(p.agent, modules > 0 ? "modules" : "", std::to_string(modules),
                                    p.seed, p.trials, "pendulum"));
  return p;
}

// Pendulum run r's results, in the store's schema (version 3):
// trials.upright_time, module_metrics 'a21', 'model' snapshots in the layout of
// core/pendulum/mlqc.h and a per-step trace of the last trial of the first
// MLQC(2) run. Synthetic: the numbers only exercise the report, they are no
// simulation. `rng` is shared by the pendulum runs, drawn in run order.
RunResult PendulumResult(int r, const SyntheticOptions& options, Rng& rng) {
  const int arm = r % 4;
  const int seed = r / 4 + 1;
  const int modules = kPendulumModules[arm];
  const int trials = options.pendulum_trials;
  RunResult result;
  const bool learns = modules > 0 && rng.UniformInt(10) < 8;
  const int learn_at = 10 + static_cast<int>(rng.UniformInt(30));
  std::vector<double> a21(modules);
  for (double& a : a21) a = -2 + 4 * rng.Uniform();
  for (int t = 1; t <= trials; ++t) {
    const bool up = learns && t >= learn_at;
    const double t_up = up ? 12 + 6 * rng.Uniform() : 3 * rng.Uniform();
    const double reward = (up ? 5.0 : -15.0) + 3 * rng.Uniform();
    TrialMetrics& m = result.trials.emplace_back();
    m.trial = t;
    m.steps = 2000;
    m.reward = Decimal(reward, 6);
    m.terminated = false;
    m.condition = 0;
    m.scalars = {{"upright_time", Decimal(t_up, 4)}};
    // The responsibilities only; no likelihood (NULL).
    m.responsibility.assign(modules, Decimal(1.0 / modules, 4));
    m.module_scalars.resize(modules);
    for (int i = 0; i < modules; ++i) {
      const double target = i % 2 == 0 ? -9.8 : 9.8;
      a21[i] += 0.1 * (target - a21[i]);
      m.module_scalars[i] = {{"a21", Decimal(a21[i], 5)}};
    }
  }
  for (int i = 0; i < modules; ++i) {
    // theta_c, a21, a22, b, k, w_r[0..6], c_theta, c_omega, M00, M01, M11,
    // ctrl_valid, P00, P01, P11, xv_theta, xv_omega.
    const double theta_c = Decimal(i % 2 == 0 ? 0.0 : M_PI, 5);
    std::vector<double> model = {theta_c, Decimal(a21[i], 5), -0.1, 1, 0};
    // w_r[0..5] = 0 and w_TT = -R/2 (R = 0.05, the resolved configuration's
    // control_cost), as MLQC holds it when R is not learned.
    model.resize(11, 0.0);
    model.push_back(-0.025);
    for (double v : {theta_c, 0.0, 0.25, 0.0, 4.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0}) {
      model.push_back(v);
    }
    result.snapshots.push_back({trials, i, "model", std::move(model)});
  }
  if (arm == 0 && seed == 1) {  // a swing-up-shaped trace of the last trial
    TrialMetrics& last = result.trials.back();
    last.trace_columns = {"t", "theta", "omega", "torque", "lambda_0", "lambda_1"};
    for (int k = 0; k < 2000; ++k) {
      const double t = 0.01 * k;
      const double up = 1 / (1 + std::exp(-(t - 6)));
      const double theta = M_PI * up * (1 + 0.1 * std::sin(3 * t) * (1 - up));
      const double omega = 0.5 * M_PI * up * (1 - up);
      for (const auto& [v, digits] :
           {std::pair{t, 2}, std::pair{theta, 4}, std::pair{omega, 4},
            std::pair{5 * std::cos(2 * t) * (1 - up), 3}, std::pair{1 - up, 4}, std::pair{up, 4}}) {
        last.trace.push_back(Decimal(v, digits));
      }
    }
  }
  return result;
}

}  // namespace

absl::Status WriteSyntheticStore(const std::string& path, const SyntheticOptions& options) {
  if (std::filesystem::exists(path)) {
    return absl::AlreadyExistsError(absl::StrCat(path, " exists; refusing to add to it"));
  }
  MMRL_ASSIGN_OR_RETURN(std::unique_ptr<store::ResultsStore> db, store::ResultsStore::Open(path));
  const int values = std::max(1, options.param_values);
  const int cells = 3 * values;
  std::vector<store::PlannedRun> plans;
  struct Planned {
    int arm, value;
  };
  std::vector<Planned> which;
  std::map<std::pair<int, int>, int> seeds;
  for (int r = 0; r < options.runs; ++r) {
    const int cell = r % cells;
    const int arm = cell % 3;
    const int value = cell / 3;
    const int seed = ++seeds[{arm, value}];
    const Arm& a = kArms[arm];
    store::PlannedRun p;
    p.experiment = "hunting";
    p.agent = a.agent;
    p.seed = static_cast<uint64_t>(seed);
    p.trials = options.trials;
    const std::string param = values > 1 ? a.param : "";
    const std::string v = ParamValue(value);
    MMRL_ASSIGN_OR_RETURN(p.config_json, ResolvedConfig(a.agent, param, v, p.seed, p.trials));
    p.run_key = param.empty()
                    ? absl::StrCat("hunting/", a.agent, "/trials=", p.trials, "/seed=", seed)
                    : absl::StrCat("hunting/", a.agent, "/", param, "=", v, "/trials=", p.trials,
                                   "/seed=", seed);
    plans.push_back(std::move(p));
    which.push_back({arm, value});
  }
  // The pendulum runs after the hunting runs (run ids in that order).
  const size_t hunting_runs = plans.size();
  for (int r = 0; r < options.pendulum_runs; ++r) {
    MMRL_ASSIGN_OR_RETURN(store::PlannedRun p, PendulumPlan(r, options));
    plans.push_back(std::move(p));
  }
  MMRL_ASSIGN_OR_RETURN(const store::RecordedPlan recorded,
                        store::RecordPlan(*db, options.sweep_name, "{\"synthetic\":true}", plans));
  const std::vector<store::RunRow>& rows = recorded.rows;
  // A new store: rows[i] is plans[i].
  bool fresh = rows.size() == plans.size();
  for (size_t i = 0; fresh && i < rows.size(); ++i) fresh = recorded.plan_index[i] == i;
  if (!fresh) return absl::InternalError(absl::StrCat(path, ": not a new store"));
  std::vector<RunResult> batch;
  for (size_t i = 0; i < hunting_runs; ++i) {
    RunResult r = HuntingResult(kArms[which[i].arm], which[i].value, values, options.trials,
                                DeriveSeed(options.seed, i));
    r.run_id = rows[i].run_id;
    batch.push_back(std::move(r));
    if (batch.size() == 20 || i + 1 == hunting_runs) {
      MMRL_RETURN_IF_ERROR(db->CommitRuns(batch));
      batch.clear();
    }
  }
  Rng rng(DeriveSeed(options.seed, 99));
  for (int r = 0; r < options.pendulum_runs; ++r) {
    RunResult result = PendulumResult(r, options, rng);
    result.run_id = rows[hunting_runs + r].run_id;
    batch.push_back(std::move(result));
  }
  return db->CommitRuns(batch);
}

}  // namespace mmrl::bench
