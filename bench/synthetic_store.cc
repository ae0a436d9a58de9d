#include "bench/synthetic_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "base/status_macros.h"
#include "core/hunting/hunting_env.h"
#include "core/util/rng.h"
#include "runner/config.h"
#include "server/store/results_store.h"
#include "server/store/sqlite.h"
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

absl::Status Exec(sqlite3* db, const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    absl::Status s = absl::InternalError(absl::StrCat(message ? message : "?", " in ", sql));
    sqlite3_free(message);
    return s;
  }
  return absl::OkStatus();
}

// Pendulum runs in the store's schema (version 3): trials.upright_time,
// module_metrics 'a21', 'model' snapshots in the layout of core/pendulum/mlqc.h
// and a per-step trace of the last trial of the first MLQC(2) run. Synthetic:
// the numbers only exercise the report, they are no simulation.
absl::Status WritePendulum(const std::string& path, int64_t sweep_id,
                           const SyntheticOptions& options) {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) {
    sqlite3_close(db);
    return absl::InternalError("cannot open " + path);
  }
  auto close = [&] { sqlite3_close(db); };
  absl::Status status = [&]() -> absl::Status {
    MMRL_RETURN_IF_ERROR(Exec(db, "BEGIN"));
    Rng rng(DeriveSeed(options.seed, 99));
    const char* agents[] = {"mlqc", "mlqc", "mlqc", "actor-critic"};
    const int modules[] = {2, 4, 8, 0};
    for (int r = 0; r < options.pendulum_runs; ++r) {
      const int arm = r % 4;
      const int seed = r / 4 + 1;
      const std::string agent = agents[arm];
      const std::string key =
          modules[arm] > 0 ? absl::StrFormat("pendulum/%s/modules=%d/trials=%d/seed=%d", agent,
                                             modules[arm], options.pendulum_trials, seed)
                           : absl::StrFormat("pendulum/%s/trials=%d/seed=%d", agent,
                                             options.pendulum_trials, seed);
      MMRL_ASSIGN_OR_RETURN(
          const std::string config,
          ResolvedConfig(agent, modules[arm] > 0 ? "modules" : "", std::to_string(modules[arm]),
                         static_cast<uint64_t>(seed), options.pendulum_trials, "pendulum"));
      MMRL_RETURN_IF_ERROR(
          Exec(db, absl::StrFormat("INSERT INTO runs(sweep_id, run_key, experiment, agent, seed, "
                                   "trials, config, status) VALUES(%d, '%s', 'pendulum', '%s', %d, "
                                   "%d, '%s', 'done')",
                                   sweep_id, key, agent, seed, options.pendulum_trials, config)));
      const int64_t run_id = sqlite3_last_insert_rowid(db);
      const bool learns = modules[arm] > 0 && rng.UniformInt(10) < 8;
      const int learn_at = 10 + static_cast<int>(rng.UniformInt(30));
      std::vector<double> a21(modules[arm]);
      for (double& a : a21) a = -2 + 4 * rng.Uniform();
      for (int t = 1; t <= options.pendulum_trials; ++t) {
        const bool up = learns && t >= learn_at;
        const double t_up = up ? 12 + 6 * rng.Uniform() : 3 * rng.Uniform();
        const double reward = (up ? 5.0 : -15.0) + 3 * rng.Uniform();
        MMRL_RETURN_IF_ERROR(
            Exec(db, absl::StrFormat("INSERT INTO trials(run_id, trial, steps, reward, terminated, "
                                     "condition, upright_time) VALUES(%d, %d, 2000, %.6f, 0, 0, "
                                     "%.4f)",
                                     run_id, t, reward, t_up)));
        for (int i = 0; i < modules[arm]; ++i) {
          const double target = i % 2 == 0 ? -9.8 : 9.8;
          a21[i] += 0.1 * (target - a21[i]);
          MMRL_RETURN_IF_ERROR(
              Exec(db, absl::StrFormat("INSERT INTO module_trials(run_id, trial, module, "
                                       "responsibility, likelihood) VALUES(%d, %d, %d, %.4f, NULL)",
                                       run_id, t, i, 1.0 / modules[arm])));
          MMRL_RETURN_IF_ERROR(Exec(
              db, absl::StrFormat("INSERT INTO module_metrics(run_id, trial, module, name, value) "
                                  "VALUES(%d, %d, %d, 'a21', %.5f)",
                                  run_id, t, i, a21[i])));
        }
      }
      for (int i = 0; i < modules[arm]; ++i) {
        // theta_c, a21, a22, b, k, w_r[0..6], c_theta, c_omega, M00, M01, M11,
        // ctrl_valid, P00, P01, P11, xv_theta, xv_omega.
        const double theta_c = i % 2 == 0 ? 0.0 : M_PI;
        std::string data = absl::StrFormat("[%.5f,%.5f,-0.1,1,0", theta_c, a21[i]);
        // w_TT = -R/2 (R = 0.05, the resolved configuration's control_cost), as
        // MLQC holds it when R is not learned.
        for (int k = 0; k < 6; ++k) data += ",0";
        data += ",-0.025";
        absl::StrAppend(&data, absl::StrFormat(",%.5f,0,0.25,0,4,1,1,0,1,0,0]", theta_c));
        MMRL_RETURN_IF_ERROR(
            Exec(db, absl::StrFormat("INSERT INTO snapshots(run_id, trial, module, kind, data) "
                                     "VALUES(%d, %d, %d, 'model', '%s')",
                                     run_id, options.pendulum_trials, i, data)));
      }
      if (arm == 0 && seed == 1) {  // a swing-up-shaped trace of the last trial
        std::string data = "[";
        for (int k = 0; k < 2000; ++k) {
          const double t = 0.01 * k;
          const double up = 1 / (1 + std::exp(-(t - 6)));
          const double theta = M_PI * up * (1 + 0.1 * std::sin(3 * t) * (1 - up));
          const double omega = 0.5 * M_PI * up * (1 - up);
          absl::StrAppend(&data, k ? "," : "",
                          absl::StrFormat("%.2f,%.4f,%.4f,%.3f,%.4f,%.4f", t, theta, omega,
                                          5 * std::cos(2 * t) * (1 - up), 1 - up, up));
        }
        data += "]";
        MMRL_RETURN_IF_ERROR(Exec(
            db, absl::StrFormat("INSERT INTO traces(run_id, trial, columns, data) VALUES(%d, %d, "
                                "'[\"t\",\"theta\",\"omega\",\"torque\",\"lambda_0\","
                                "\"lambda_1\"]', '%s')",
                                run_id, options.pendulum_trials, data)));
      }
    }
    return Exec(db, "COMMIT");
  }();
  close();
  return status;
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
  MMRL_ASSIGN_OR_RETURN(const store::RecordedPlan recorded,
                        store::RecordPlan(*db, options.sweep_name, "{\"synthetic\":true}", plans));
  const int64_t sweep_id = recorded.sweep_id;
  const std::vector<store::RunRow>& rows = recorded.rows;
  std::vector<RunResult> batch;
  for (size_t i = 0; i < rows.size(); ++i) {
    const size_t p = recorded.plan_index[i];  // == i: a new store
    RunResult r = HuntingResult(kArms[which[p].arm], which[p].value, values, options.trials,
                                DeriveSeed(options.seed, p));
    r.run_id = rows[i].run_id;
    batch.push_back(std::move(r));
    if (batch.size() == 20 || i + 1 == rows.size()) {
      MMRL_RETURN_IF_ERROR(db->CommitRuns(batch));
      batch.clear();
    }
  }
  db.reset();
  if (options.pendulum_runs > 0) MMRL_RETURN_IF_ERROR(WritePendulum(path, sweep_id, options));
  return absl::OkStatus();
}

}  // namespace mmrl::bench
