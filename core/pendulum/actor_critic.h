// The non-modular baseline: the continuous-time actor-critic of Doya (2000),
// "Reinforcement learning in continuous time and space", as SPEC section 7
// describes it ([D-r] defaults), run on the MMRL pendulum and reward.
//
//   critic  V(x) = sum_k w_k b_k(x), a normalised Gaussian network on a
//           15 x 15 grid: th periodic over [-pi, pi), w over [-w_range, w_range];
//           b_k = a_k / sum_l a_l, a_k = exp(-sum_d ((x_d - c_kd) / s_d)^2), s_d = spacing [A]
//   TD      delta = r + [(1 - dt/tau) V(x(t+dt)) - V(x(t))] / dt
//   traces  de_k/dt = -e_k / kappa + b_k(x);   dw/dt = eta delta e
//   actor   u = Tmax s(A(x) + sigma n(t)), s(z) = (2/pi) atan(pi z / 2),
//           A(x) = sum_k wA_k b_k(x),  dwA_k/dt = eta_A delta n b_k(x)
//   noise   tau_n dn/dt = -n + N(t), simulated as an exact OU process with unit
//           stationary variance [A];  sigma = sigma0 min(1, max(0, (V1 - V)/(V1 - V0)))
// Only the basis functions within `window` grid cells of the state are
// evaluated (7 x 7 by default; the ones left out weigh < 1e-5 of the sum) [A];
// the exponentials are separable, so a step costs 14 exponentials.
// Not thread-safe.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/pendulum/pendulum_env.h"
#include "core/run.h"
#include "core/util/rng.h"

namespace mmrl::pendulum {

struct ActorCriticOptions {
  int grid_theta = 15;              // centres along th [D-r]
  int grid_omega = 15;              // centres along w [D-r]
  double omega_range = 1.25 * kPi;  // w centres over [-range, range] [D-r] 5 pi / 4
  int window = 3;                   // evaluate centres within +-window cells [A]
  double tau = 1.0;                 // discount time constant, s [D-r]
  double kappa = 0.1;               // eligibility time constant, s [D-r]
  double eta = 1.0;                 // critic learning rate [D-r]
  double eta_actor = 5.0;           // actor learning rate [D-r]
  double tau_n = 1.0;               // noise filter time constant, s [D-r]
  double sigma0 = 0.5;              // noise amplitude [D-r]
  double v0 = 0.0;                  // noise schedule thresholds V0, V1 [D-r]
  double v1 = 1.0;

  std::string Validate() const;
};

struct TaskInfo;

class ActorCriticAgent {
 public:
  using Options = ActorCriticOptions;
  ActorCriticAgent(const ActorCriticOptions& options, const TaskInfo& task, uint64_t seed);

  void BeginTrial(int trial);
  double Act(const PendulumState& x);
  void Observe(const PendulumState& x, double torque, double thdd, double reward,
               const PendulumState& next);
  void EndTrial(double upright_time);

  int num_modules() const { return 0; }
  std::span<const double> responsibilities() const { return {}; }
  void TrialScalars(std::vector<NamedValue>* out) const;
  void ModuleScalars(int, std::vector<NamedValue>*) const {}
  // Kinds "critic" and "actor" (module 0): the grid weights, index i_th + 15 i_w.
  void Snapshot(int trial, std::vector<ModuleSnapshot>* out) const;

  double Value(const PendulumState& x) const;
  double ActorOutput(const PendulumState& x) const;

 private:
  struct Basis {
    int n = 0;
    int index[64];
    double value[64];
  };
  void Features(const PendulumState& x, Basis* out) const;
  static double Dot(const std::vector<double>& w, const Basis& b);

  ActorCriticOptions o_;
  double dt_, t_max_;
  Rng rng_;
  std::vector<double> w_, wa_, e_;
  double noise_ = 0;      // n(t)
  double sigma_ = 0;      // sigma in force at the last action
  double sigma_sum_ = 0;  // over the trial
  int steps_ = 0;
  double decay_n_, gain_n_;
  Basis cur_;
};

}  // namespace mmrl::pendulum
