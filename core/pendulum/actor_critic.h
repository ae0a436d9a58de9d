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
//           stationary variance [A], N(t) by Marsaglia's polar method using
//           both variates of each pair;  sigma = sigma0 min(1, max(0, (V1 - V)/(V1 - V0)))
// Only the basis functions within `window` grid cells of the state are
// evaluated (7 x 7 by default; the ones left out weigh < 1e-5 of the sum) [A].
// The Gaussians are separable and the centres uniform, so along each axis
//   a_d = exp(-(z - d)^2) = exp(-z^2) exp(2 z)^d exp(-d^2),  d = -window..window,
// where exp(-z^2) exp(2 z)^-window cancels in the normalisation (which
// factorises by axis): one exponential per axis.
//
// The critic's update touches only those basis functions too, exactly (up to
// rounding): the trace is stored as e = s * e_hat with one global scale s
// (the decay multiplies s), and w is kept as w = u + C e_hat, where C sums
// g_t s_t over the steps (g_t = eta delta_t dt): "w += g e for every k" is
// then C += g s, and a change of e_hat_k by x moves u_k by -C x. Every
// kRenormScale of decay, u absorbs C e_hat and e_hat absorbs s (s = 1, C = 0),
// which keeps C e_hat within a few orders of w.
// Weights are stored by th row, with the w columns padded by `window` zeros
// on each side, so that every window is a dense (2 window + 1)^2 block; the
// padding's basis values are 0, so it stays 0.
// Features are computed once per step: Observe's features of x(t + dt) are
// the next Act's features of the same state. So are the window's dot
// products: Observe reads U = sum u_k b_k(x'), E = sum e_hat_k b_k(x') and
// A = sum wA_k b_k(x') at x' = x(t + dt) in one pass, and its own update
// (on the window of x) moves them by the overlap O = sum_k b_k(x) b_k(x')
// times a scalar, so Act's V(x') and A(x') after the update are
//   V = (U - C add O) + C' (E + add O),  A = A + ga O     (see Observe)
// with no second pass over the weights (the overlap factorises by axis).
// Not thread-safe.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "core/pendulum/agent.h"
#include "core/pendulum/pendulum_env.h"
#include "core/run.h"
#include "core/util/params.h"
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
  // The parameters by configuration name (core/util/params.h).
  static constexpr auto Params() {
    using O = ActorCriticOptions;
    return std::tuple{Param("grid_theta", &O::grid_theta),
                      Param("grid_omega", &O::grid_omega),
                      Param("omega_range", &O::omega_range),
                      Param("window", &O::window),
                      Param("tau", &O::tau),
                      Param("kappa", &O::kappa),
                      Param("eta", &O::eta),
                      Param("eta_actor", &O::eta_actor),
                      Param("tau_n", &O::tau_n),
                      Param("sigma0", &O::sigma0),
                      Param("v0", &O::v0),
                      Param("v1", &O::v1)};
  }
};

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
  // Kinds "critic" and "actor" (module 0): the grid weights, index
  // i_th + grid_theta i_w (Figure 7's baseline).
  std::vector<SnapshotKind> snapshot_kinds() const;
  void Snapshot(int trial, std::vector<ModuleSnapshot>* out) const;

  // Test hook: false makes every agent use the SSE2 build of the window
  // kernels even on a CPU with AVX (the two give the same bits).
  static void AllowWideLanes(bool allowed);

  double Value(const PendulumState& x) const;
  double ActorOutput(const PendulumState& x) const;

 private:
  static constexpr double kRenormScale = 1.0 / 256;
  // The window around a state: rows (th) and the first padded column (w), and
  // the normalised per-axis Gaussians; b(row[i], col + j) = at[i] aw[j].
  struct Basis {
    int row[7];  // offset of each th row in the weight arrays
    int col = 0;
    int r0 = 0;  // th row index of row[0]
    double at[7], aw[7];
  };
  void Features(const PendulumState& x, Basis* out) const;
  template <int W>
  void FeaturesW(const PendulumState& x, Basis* out) const;
  double Dot(const std::vector<double>& w, const Basis& b) const;
  double CriticDot(const Basis& b) const;  // sum_k (u_k + C e_hat_k) b_k
  // CriticDot(b) and Dot(wa_, b) at once, for the window width 7.
  void CriticAndActorDot7(const Basis& b, double* v, double* actor) const;
  // The same with the window width W known at compile time (W = 0: width_).
  template <int W>
  double DotW(const std::vector<double>& w, const Basis& b) const;
  template <int W>
  double CriticDotW(const Basis& b) const;
  template <int W>
  void UpdateW(double add, double shift, double ga);
  // sum_k b(x)_k b(x')_k of two windows of width 7 (grid_theta >= 14).
  double Overlap7(const Basis& x, const Basis& next) const;
  void FlushAll();  // u absorbs C e_hat, e_hat absorbs s
  int Index(int i_theta, int i_omega) const { return i_theta * stride_ + i_omega + o_.window; }

  ActorCriticOptions o_;
  double dt_, t_max_;
  Rng rng_;
  int width_ = 7, stride_ = 0;      // window width 2 win + 1; padded row length
  std::vector<double> u_, wa_;      // critic w = u + C e_hat; actor weights
  std::vector<double> e_;           // e_hat: the trace is s_ * e_hat
  double s_ = 1, c_ = 0;            // trace scale s and C
  double decay_e_;                  // 1 - dt / kappa
  double discount_ = 1;             // 1 - dt / tau
  double inv_dt_ = 1;               // 1 / dt
  double inv_st_ = 1, inv_sw_ = 1;  // 1 / grid spacing along th and w
  double inv_v_span_ = 1;           // 1 / (V1 - V0)
  double exp_d2_[8];                // exp(-d^2), d = 0..window
  double noise_ = 0;                // n(t)
  double sigma_ = 0;                // sigma in force at the last action
  double sigma_sum_ = 0;            // over the trial
  int steps_ = 0;
  double decay_n_, gain_n_;
  static constexpr int kNormalBatch = 64;  // even: whole polar pairs
  double normals_[kNormalBatch] = {};
  int normal_next_ = kNormalBatch;  // next unused entry of normals_
  double NextNormal();              // N(0, 1), both variates of each polar pair used
  Basis buf_[2];
  Basis* cur_ = &buf_[0];    // features of the state of the last Act
  Basis* next_ = &buf_[1];   // features of the last Observe's next state
  double v_cur_ = 0;         // V(x) at the last Act
  PendulumState next_x_;     // that state
  bool next_valid_ = false;  // next_ may be reused by Act
  // V and A at next_x_ after Observe's update (when incremental_): Act's.
  bool incremental_ = false;  // width 7 and grid_theta >= 14
  double next_v_ = 0, next_a_ = 0;
};
static_assert(PendulumAgentType<ActorCriticAgent>);

// atan x as the actor's squashing function computes it (fdlibm's reduction
// and coefficients; within 2 ulp of DetAtan). Exposed for its test.
double ActorAtan(double x);

}  // namespace mmrl::pendulum
