#include "core/pendulum/optimum.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace mmrl::pendulum {
namespace {

// The task with one parameter set for every trial.
PendulumOptions OneCondition(const PendulumOptions& task, int condition) {
  PendulumOptions o = task;
  if (condition == 1) {
    o.m = task.m2;
    o.l = task.l2;
  }
  o.switch_trial = 0;
  return o;
}

bool Upright(double theta) { return std::abs(WrapAngle(theta - kPi)) < kPi / 4; }

// The value function on the grid, bilinear between nodes: periodic in theta,
// clamped in omega. Nodes are theta_i = -pi + i d_theta, omega_j = -omega_max
// + j d_omega, stored at j * stride + i with one padding column (i =
// theta_nodes, a copy of i = 0), so that a cell's four nodes are always base,
// base + 1, base + stride, base + stride + 1: a stencil is 12 bytes, and the
// backward pass, which streams one per (node, torque) per stage, is bound by
// memory bandwidth.
class Grid {
 public:
  explicit Grid(const OptimumGrid& g)
      : nt_(g.theta_nodes),
        nw_(g.omega_nodes),
        wmax_(g.omega_max),
        dt_(2 * kPi / g.theta_nodes),
        dw_(2 * g.omega_max / (g.omega_nodes - 1)) {}

  int nodes() const { return nt_ * nw_; }
  // Values per stage, padding included.
  size_t stage_size() const { return static_cast<size_t>(nt_ + 1) * nw_; }
  // Node n (0 <= n < nodes()) and its place in a stage.
  PendulumState Node(int n) const { return {-kPi + (n % nt_) * dt_, -wmax_ + (n / nt_) * dw_}; }
  size_t Slot(int n) const { return static_cast<size_t>(n / nt_) * (nt_ + 1) + n % nt_; }
  // Copies column 0 into the padding column of a stage.
  void Pad(float* v) const {
    for (int j = 0; j < nw_; ++j)
      v[static_cast<size_t>(j) * (nt_ + 1) + nt_] = v[static_cast<size_t>(j) * (nt_ + 1)];
  }

  struct Stencil {
    int32_t base;
    float ft, fw;  // fractions along theta and omega
  };
  Stencil Around(PendulumState x) const {
    double ft = (WrapAngle(x.theta) + kPi) / dt_;
    double fw = (std::clamp(x.omega, -wmax_, wmax_) + wmax_) / dw_;
    const int i = std::min(static_cast<int>(std::floor(ft)), nt_ - 1);
    const int j = std::min(static_cast<int>(std::floor(fw)), nw_ - 2);
    return {j * (nt_ + 1) + i, static_cast<float>(ft - i), static_cast<float>(fw - j)};
  }
  float Interpolate(const Stencil& s, const float* v) const {
    const float* a = v + s.base;
    const float* b = a + nt_ + 1;
    const float lo = a[0] + s.ft * (a[1] - a[0]);
    const float hi = b[0] + s.ft * (b[1] - b[0]);
    return lo + s.fw * (hi - lo);
  }

 private:
  int nt_, nw_;
  double wmax_, dt_, dw_;
};

// Holds torque u for `steps` integration steps from the env's state; returns
// the integral of r dt over them (the run's own sum: r at each step's start).
double Hold(PendulumEnv& env, double u, int steps, double dt) {
  double reward = 0;
  PendulumEnv::StartValues start;
  for (int k = 0; k < steps; ++k) {
    env.Step(u, &start);
    reward += start.reward * dt;
  }
  return reward;
}

// The problem on the grid: the torques, the transition table and the
// backward step V_k(x) = max_u [ r(x, u) + V_{k+1}(x'(x, u)) ], V_K = 0.
class Problem {
 public:
  Problem(const PendulumOptions& o, const OptimumGrid& g)
      : grid_(g),
        decisions_(o.steps_per_trial() / g.hold_steps),
        hold_(g.hold_steps),
        na_(g.torque_levels) {
    for (int a = 0; a < na_; ++a) torques_.push_back(-o.t_max + 2 * o.t_max * a / (na_ - 1));
    const int n = grid_.nodes();
    // The transitions do not depend on the stage: one table, n x na.
    next_ = std::vector<Grid::Stencil>(static_cast<size_t>(n) * na_);
    reward_ = std::vector<float>(next_.size());
    // The grid's model of a decision: model_steps RK4 steps spanning the
    // decision's hold_steps steps of dt [A]; it only guides the policy, whose
    // J is then measured in the task's own integrator (Simulate).
    PendulumOptions model = o;
    model.dt = o.dt * g.hold_steps / g.model_steps;
    PendulumEnv env(model, 0);
    env.Reset(1);
    for (int s = 0; s < n; ++s) {
      for (int a = 0; a < na_; ++a) {
        env.SetState(grid_.Node(s));
        const size_t k = static_cast<size_t>(s) * na_ + a;
        reward_[k] = static_cast<float>(Hold(env, torques_[a], g.model_steps, model.dt));
        next_[k] = grid_.Around(env.state());
      }
    }
  }

  const Grid& grid() const { return grid_; }
  int decisions() const { return decisions_; }
  int hold_steps() const { return hold_; }
  const std::vector<double>& torques() const { return torques_; }

  void Backstep(const float* later, float* now) const {
    const int n = grid_.nodes();
    for (int s = 0; s < n; ++s) {
      const size_t k = static_cast<size_t>(s) * na_;
      float best = reward_[k] + grid_.Interpolate(next_[k], later);
      for (int a = 1; a < na_; ++a) {
        best = std::max(best, reward_[k + a] + grid_.Interpolate(next_[k + a], later));
      }
      now[grid_.Slot(s)] = best;
    }
    grid_.Pad(now);
  }

 private:
  Grid grid_;
  int decisions_, hold_, na_;
  std::vector<double> torques_;
  std::vector<Grid::Stencil> next_;
  std::vector<float> reward_;
};

// One simulated trial of the greedy policy.
struct Trial {
  PendulumEnv env;
  double j = 0, j_grid = 0, upright = 0, first_upright = -1, max_abs_omega = 0;
};

// One decision of a trial at `stage`: the torque whose held step plus the
// next stage's value (`later`) is largest, then held in the task's integrator.
void Decide(const PendulumOptions& o, const Problem& p, int stage, const float* later, Trial& t) {
  const int hold = p.hold_steps();
  double best = -std::numeric_limits<double>::infinity(), u = 0;
  for (double torque : p.torques()) {
    PendulumEnv look = t.env;
    const double q =
        Hold(look, torque, hold, o.dt) + p.grid().Interpolate(p.grid().Around(look.state()), later);
    if (q > best) best = q, u = torque;
  }
  PendulumEnv::StartValues at;
  for (int k = 0; k < hold; ++k) {
    const PendulumState x = t.env.state();
    if (Upright(x.theta)) {
      t.upright += o.dt;
      if (t.first_upright < 0) t.first_upright = (stage * hold + k) * o.dt;
    }
    t.max_abs_omega = std::max(t.max_abs_omega, std::abs(x.omega));
    t.env.Step(u, &at);
    t.j += at.reward * o.dt;
  }
}

bool StagesFit(int stages, const Grid& grid, size_t max_stage_bytes) {
  return static_cast<double>(stages) * static_cast<double>(grid.stage_size() * sizeof(float)) <=
         static_cast<double>(max_stage_bytes);
}

// Every stage of the backward pass: stages[k] = V_k, k = 0..K, V_K = 0.
std::vector<std::vector<float>> AllStages(const Problem& p) {
  const int K = p.decisions();
  std::vector<std::vector<float>> stages(static_cast<size_t>(K) + 1);
  stages[K].assign(p.grid().stage_size(), 0.0f);
  for (int k = K - 1; k >= 0; --k) {
    stages[k].resize(stages[K].size());
    p.Backstep(stages[k + 1].data(), stages[k].data());
  }
  return stages;
}

std::vector<Trial> StartTrials(const PendulumOptions& o, const Problem& p,
                               const std::vector<PendulumState>& starts, const float* v0) {
  std::vector<Trial> trials(starts.size(), Trial{PendulumEnv(o, 0)});
  for (size_t i = 0; i < starts.size(); ++i) {
    Trial& t = trials[i];
    t.env.Reset(1);
    t.env.SetState(starts[i]);
    t.j_grid = p.grid().Interpolate(p.grid().Around(t.env.state()), v0);
  }
  return trials;
}

// The greedy policy of `K` decisions from every start, on the values of a
// backward pass of K or more stages: a finite-horizon value depends only on
// the stages to go, so decision k of this horizon reads stages[offset + k +
// 1], offset = stages.size() - 1 - K (0 for the pass's own horizon).
std::vector<Trial> Simulate(const PendulumOptions& o, const Problem& p,
                            const std::vector<PendulumState>& starts,
                            const std::vector<std::vector<float>>& stages, int K) {
  const size_t offset = stages.size() - 1 - static_cast<size_t>(K);
  std::vector<Trial> trials = StartTrials(o, p, starts, stages[offset].data());
  for (int k = 0; k < K; ++k) {
    for (Trial& t : trials) Decide(o, p, k, stages[offset + k + 1].data(), t);
  }
  return trials;
}

// Solves the problem and simulates its greedy policy from every start. When
// the K + 1 stages fit in max_stage_bytes (on the report's 216 x 217 nodes,
// 38 MB for 20-s trials, Figure 7's, 76 MB for Figure 8's 40-s ones) the
// backward pass keeps them all: a third less work than what follows.
// Otherwise it keeps every stride-th stage (checkpoints); the trials then
// walk forward one segment of stages at a time, its stages recomputed from
// the checkpoint that ends it: (K / stride + stride) stages in memory instead
// of K (8 MB instead of 75 MB on 216 x 217 nodes and 400 decisions), for one
// more backward pass. The same bits either way.
std::vector<Trial> SolveAndSimulate(const PendulumOptions& o, const Problem& p,
                                    const std::vector<PendulumState>& starts,
                                    size_t max_stage_bytes) {
  const int K = p.decisions();
  if (StagesFit(K + 1, p.grid(), max_stage_bytes)) return Simulate(o, p, starts, AllStages(p), K);
  const size_t size = p.grid().stage_size();
  const int stride = std::max(1, static_cast<int>(std::ceil(std::sqrt(K))));
  std::vector<std::vector<float>> checkpoint(static_cast<size_t>(K / stride + 2));
  auto slot = [&](int stage) -> std::vector<float>& {
    return checkpoint[stage == K ? checkpoint.size() - 1 : static_cast<size_t>(stage / stride)];
  };
  std::vector<float> later(size, 0.0f), now(size);
  slot(K) = later;
  for (int stage = K - 1; stage >= 0; --stage) {
    p.Backstep(later.data(), now.data());
    std::swap(later, now);
    if (stage % stride == 0) slot(stage) = later;
  }
  std::vector<Trial> trials = StartTrials(o, p, starts, slot(0).data());
  // segment[i]: the values of stage a + i, recomputed (0 < i < b - a); the
  // checkpoint holds stage b's.
  std::vector<std::vector<float>> segment(static_cast<size_t>(stride));
  for (int a = 0; a < K; a += stride) {
    const int b = std::min(a + stride, K);
    auto values = [&](int stage) {
      return stage == b ? slot(b).data() : segment[stage - a].data();
    };
    for (int stage = b - 1; stage > a; --stage) {
      segment[stage - a].resize(size);
      p.Backstep(values(stage + 1), segment[stage - a].data());
    }
    for (int stage = a; stage < b; ++stage) {
      for (Trial& t : trials) Decide(o, p, stage, values(stage + 1), t);
    }
  }
  return trials;
}

// The task of one condition, its grid with omega_max filled in, its starts.
struct Setup {
  PendulumOptions o;
  OptimumGrid g;
  std::vector<PendulumState> starts;
};
Setup SetUp(const PendulumOptions& task, int condition, const OptimumGrid& grid) {
  Setup s{OneCondition(task, condition), grid, {}};
  if (s.g.omega_max <= 0) s.g.omega_max = 3 * std::sqrt(s.o.g / s.o.l);  // [A], see OptimumGrid
  if (s.o.start_rule == StartRule::kFixed) {
    s.starts.push_back({s.o.start_theta, s.o.start_omega});
  } else {
    for (int i = 0; i < s.g.starts; ++i) {
      s.starts.push_back({(2.0 * (i + 0.5) / s.g.starts - 1) * s.o.start_range, 0.0});
    }
  }
  return s;
}

OptimumResult Summarise(const std::vector<Trial>& trials, int decisions, const Setup& s) {
  OptimumResult r;
  r.grid = s.g;
  const double trial_time = decisions * s.g.hold_steps * s.o.dt;
  for (const Trial& t : trials) {
    r.j += t.j;
    r.j_grid += t.j_grid;
    r.upright_time += t.upright;
    r.time_to_upright += t.first_upright < 0 ? trial_time : t.first_upright;
    r.never_upright += t.first_upright < 0 ? 1 : 0;
    r.max_abs_omega = std::max(r.max_abs_omega, t.max_abs_omega);
  }
  const double count = static_cast<double>(trials.size());
  r.j /= count;
  r.j_grid /= count;
  r.upright_time /= count;
  r.time_to_upright /= count;
  r.upright_share = trial_time > 0 ? r.upright_time / trial_time : 0;
  return r;
}

}  // namespace

OptimumResult SolveOptimum(const PendulumOptions& task, int condition, const OptimumGrid& grid) {
  const Setup s = SetUp(task, condition, grid);
  const Problem problem(s.o, s.g);
  return Summarise(SolveAndSimulate(s.o, problem, s.starts, s.g.max_stage_bytes),
                   problem.decisions(), s);
}

std::vector<OptimumResult> SolveOptimumHorizons(const PendulumOptions& task, int condition,
                                                const OptimumGrid& grid,
                                                const std::vector<double>& trial_times) {
  std::vector<OptimumResult> results;
  if (trial_times.empty()) return results;
  PendulumOptions longest = task;
  longest.trial_time = *std::max_element(trial_times.begin(), trial_times.end());
  Setup s = SetUp(longest, condition, grid);
  const Problem problem(s.o, s.g);
  if (!StagesFit(problem.decisions() + 1, problem.grid(), s.g.max_stage_bytes)) {
    for (double t : trial_times) {
      PendulumOptions one = task;
      one.trial_time = t;
      results.push_back(SolveOptimum(one, condition, grid));
    }
    return results;
  }
  // Nothing but the number of decisions depends on the trial's length (the
  // transitions, rewards and grid do not): one backward pass serves them all.
  const std::vector<std::vector<float>> stages = AllStages(problem);
  for (double t : trial_times) {
    s.o.trial_time = t;
    const int decisions = s.o.steps_per_trial() / s.g.hold_steps;
    results.push_back(Summarise(Simulate(s.o, problem, s.starts, stages, decisions), decisions, s));
  }
  return results;
}

ConvergedOptimum SolveConverged(const PendulumOptions& task, int condition,
                                const OptimumGrid& start, double tolerance, int max_grids) {
  OptimumGrid g = start;
  ConvergedOptimum c{};
  c.fine = SolveOptimum(task, condition, g);
  c.refinements = 1;
  do {
    c.coarse = c.fine;
    g.theta_nodes = (g.theta_nodes * 3 + 1) / 2;
    g.omega_nodes = (g.omega_nodes * 3 + 1) / 2;
    if (c.refinements == 1) g.torque_levels = 2 * g.torque_levels - 1;  // halves the spacing
    c.fine = SolveOptimum(task, condition, g);
    ++c.refinements;
    c.relative_change = std::abs(c.fine.j - c.coarse.j) / std::max(std::abs(c.fine.j), 1e-9);
    c.converged = c.relative_change < tolerance;
  } while (!c.converged && c.refinements < std::max(2, max_grids));
  return c;
}

}  // namespace mmrl::pendulum
