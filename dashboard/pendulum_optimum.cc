#include "dashboard/pendulum_optimum.h"

#include <algorithm>
#include <cstddef>
#include <future>
#include <map>
#include <mutex>
#include <semaphore>
#include <set>
#include <thread>

#include "absl/strings/str_format.h"
#include "runner/config.h"
#include "runner/pendulum_config.h"

namespace mmrl::dashboard {
namespace {

struct Task {
  std::string key;     // equal iff the same optimisation problem
  std::string family;  // equal iff the same problem but for the trial's length
  pendulum::PendulumOptions env;
  int condition = 0;
};

std::optional<Task> TaskOf(const ReportData& data, int run, int condition) {
  if (data.optimum_nodes <= 0 || run < 0 || run >= static_cast<int>(data.runs.size())) {
    return std::nullopt;
  }
  const RunInfo& info = data.runs[run];
  if (info.experiment != "pendulum") return std::nullopt;
  absl::StatusOr<v1::RunSpec> spec = runner::FromJson(info.config_json);
  if (!spec.ok() || !spec->has_pendulum()) return std::nullopt;
  Task t;
  t.env = runner::FromProto(spec->pendulum());
  if (!t.env.Validate().empty()) return std::nullopt;
  // The DP's cost grows with the trial's length (one backward stage per 0.1 s);
  // past kMaxOptimumTrialTime the report leaves the optimum out rather than
  // spend minutes on it (`mmrl optimum --experiment pendulum` still solves it).
  if (t.env.trial_time > kMaxOptimumTrialTime) return std::nullopt;
  t.condition = condition;
  const pendulum::PendulumOptions& e = t.env;
  const double m = condition == 0 ? e.m : e.m2, l = condition == 0 ? e.l : e.l2;
  // Every field SolveOptimum reads, at full precision.
  t.family = absl::StrFormat("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %d %.17g %.17g %.17g %d", m,
                             l, e.g, e.mu, e.t_max, e.R, e.dt, static_cast<int>(e.start_rule),
                             e.start_range, e.start_theta, e.start_omega, data.optimum_nodes);
  t.key = absl::StrFormat("%s %.17g", t.family, e.trial_time);
  return t;
}

struct Memo {
  std::mutex mu;
  std::map<std::string, std::shared_future<pendulum::OptimumResult>> solved;
};

Memo& TheMemo() {
  static Memo* memo = new Memo();  // never destroyed: futures may outlive main's statics
  return *memo;
}

// Solves the tasks not yet known, on one thread per family (tasks that differ
// only in the trial's length share one backward pass:
// pendulum::SolveOptimumHorizons), at most one solve per core at a time: a
// solve holds up to OptimumGrid::max_stage_bytes (96 MB) of values and ~8 MB
// of transitions, and a sweep may have many tasks.
void SolveMissing(const std::vector<Task>& tasks, int nodes) {
  Memo& memo = TheMemo();
  std::lock_guard<std::mutex> lock(memo.mu);
  std::map<std::string, std::vector<const Task*>> families;  // the missing, deduplicated
  std::set<std::string> keys;
  for (const Task& t : tasks) {
    if (memo.solved.count(t.key) == 0 && keys.insert(t.key).second) {
      families[t.family].push_back(&t);
    }
  }
  pendulum::OptimumGrid grid;
  grid.theta_nodes = nodes;
  grid.omega_nodes = nodes + 1;
  grid.torque_levels = 11;  // half the cost of 21; J 0.2-0.4% lower on the paper's tasks
  for (const auto& [family, members] : families) {
    std::vector<double> times;
    for (const Task* t : members) times.push_back(t->env.trial_time);
    std::shared_future<std::vector<pendulum::OptimumResult>> all =
        std::async(std::launch::async, [env = members.front()->env, c = members.front()->condition,
                                        grid, times] {
          static std::counting_semaphore<> cores(
              std::max<std::ptrdiff_t>(1, std::thread::hardware_concurrency()));
          cores.acquire();
          struct Release {
            ~Release() { cores.release(); }
          } release;
          return pendulum::SolveOptimumHorizons(env, c, grid, times);
        }).share();
    for (size_t i = 0; i < members.size(); ++i) {
      memo.solved.emplace(members[i]->key, std::async(std::launch::deferred, [all, i] {
                                             return all.get()[i];
                                           }).share());
    }
  }
}

std::shared_future<pendulum::OptimumResult> Solve(const Task& task, int nodes) {
  SolveMissing({task}, nodes);
  Memo& memo = TheMemo();
  std::lock_guard<std::mutex> lock(memo.mu);
  return memo.solved.at(task.key);
}

}  // namespace

void PrefetchPendulumOptima(const ReportData& data,
                            const std::vector<std::pair<int, int>>& run_conditions) {
  std::vector<Task> tasks;
  for (const auto& [run, condition] : run_conditions) {
    if (std::optional<Task> t = TaskOf(data, run, condition)) tasks.push_back(*std::move(t));
  }
  SolveMissing(tasks, data.optimum_nodes);
}

std::optional<TaskOptimum> PendulumOptimumOf(const ReportData& data, int run, int condition) {
  std::optional<Task> t = TaskOf(data, run, condition);
  if (!t) return std::nullopt;
  TaskOptimum o;
  o.result = Solve(*t, data.optimum_nodes).get();
  o.trial_time = t->env.trial_time;
  o.m = condition == 0 ? t->env.m : t->env.m2;
  o.l = condition == 0 ? t->env.l : t->env.l2;
  return o;
}

std::string OptimumContext(const ReportData& data, int run, int condition) {
  const std::optional<TaskOptimum> o = PendulumOptimumOf(data, run, condition);
  if (!o) return "";
  const pendulum::OptimumResult& r = o->result;
  return absl::StrFormat("task optimum {%g, %g}: J %.2f, upright after %.1f s, %.1f of %g s up",
                         o->m, o->l, r.j, r.time_to_upright, r.upright_time, o->trial_time);
}

}  // namespace mmrl::dashboard
