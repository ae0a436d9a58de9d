// MLQC: continuous multiple model-based RL with linear-quadratic modules
// (Secs. 2.1-2.3, 3.2-3.3; SPEC section 5).
//
// Module i works in local coordinates xt = (wrap(th - thc_i), w) (SPEC 5.1)
// and holds
//   a dynamic model   thdd_i = a21 xt_th + a22 w + b T + k             (eq 39, SPEC 5.2)
//   a reward model    r_i = w'psi, psi = (1, xt, w, xt^2, xt w, w^2, T^2)  (eq 40, SPEC 5.3)
//                     Q_i = -[[2 w_tt, w_tw], [w_tw, 2 w_ww]], q_i = (w_t, w_w), R_i = -2 w_TT
//   a value/controller from the discounted Riccati equation (eq 42), the
//   value centre (eq 43) and u_i = -R_i^-1 B_i'P_i (xt - xv_i)        (eq 45)
// The torque is u = sum_i lambda_i u_i, clipped after mixing             (eq 46) [A]
// The responsibility combines the spatial prior (eq 28) with the low-pass
// filtered prediction error (eqs 26-27, 13) in log space:
//   log lambda_i = -d'M_i^-1 d / 2 - E_i / (2 sigma^2) - logsumexp,  d = x - c_i (angle wrapped)
// The centres and shapes follow eqs 29-30; sigma is annealed per trial (eq 48).
//
// Timing within a step (SPEC 5.8 pitfalls): the control at t uses lambda from
// the errors up to t - dt and the prior at x(t) (the "prior" lambda); after
// the step's derivative is observed, E_i includes the current error and the
// posterior lambda weights learning, the centre updates and E_k.
//
// Presets (SPEC 5.8): MlqcOptions{} is B1 (the Figure 7 default); PaperOptions()
// is the literal reading of SPEC 5.2-5.5; B0Options() is B0; B2Options() is
// B1 with RLS-with-forgetting dynamics and tau_p = 0.05 s. Not thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "core/pendulum/agent.h"
#include "core/pendulum/learner.h"
#include "core/pendulum/mlqc_snapshot.h"
#include "core/pendulum/pendulum_env.h"
#include "core/pendulum/riccati.h"
#include "core/run.h"
#include "core/util/params.h"
#include "core/util/rng.h"

namespace mmrl::pendulum {

enum class ErrorFilter {
  kLiteral = 0,   // dE/dt = -E/tau_p + e^2 (eq 27 read literally) [P]
  kUnitGain = 1,  // tau_p dE/dt = -E + e^2 [A] SPEC 5.5
};

inline constexpr EnumName<ErrorFilter> kErrorFilterNames[] = {
    {ErrorFilter::kLiteral, "LITERAL"}, {ErrorFilter::kUnitGain, "UNIT_GAIN"}};
constexpr std::span<const EnumName<ErrorFilter>> EnumNames(ErrorFilter) {
  return kErrorFilterNames;
}

struct MlqcOptions {
  int modules = 2;  // n [P] (2, 4, 8)
  // Value and controller (eqs 41-46).
  double tau = 0.75;              // discount time constant of eq 42, s [A] B0/B1 (paper reading: 1)
  double riccati_interval = 1.0;  // s between Riccati solves (also at every trial start) [A]
  bool fallback_zero = false;     // no solution: u_i = 0 instead of the last valid P_i [A]
  // Dynamic model (eq 39).
  LearningRule dyn_rule = LearningRule::kNlms;  // [A] B0: normalised LMS
  double dyn_eta = 10.0;                        // LMS/NLMS rate [A] B0
  LearningRule rew_rule = LearningRule::kRls;   // [A] B0: RLS without forgetting
  double rew_eta = 1.0;                         // LMS/NLMS rate of the reward model [A]
  double forget_time = 20.0;                    // s, RLS forgetting [A] SPEC 5.2
  double init_cov = 100.0;                      // RLS initial covariance [A] SPEC 5.2
  bool learn_b = false;        // learn the torque gain b [A] B0: held at the task value
  bool learn_r = false;        // learn R_i from the T^2 feature [A] B0: held at the task value
  double b_floor = 0.02;       // floor of a learned b [A] SPEC 5.8
  double torque_scale = 1.0;   // the T regressor is T * torque_scale [A] (Figure 8: 1/Tmax)
  double a21_range = 12.0;     // a21 ~ U[-a21_range, a21_range] [A] SPEC 5.2
  bool b_init_random = false;  // b ~ U[0.5, 1.5] instead of the task's 1/(m l^2) [A]
  double torque_noise = 0.0;   // sd of white Gaussian torque noise added before clipping [A]
  // Responsibility (eqs 13, 26-30).
  ErrorFilter error_filter = ErrorFilter::kUnitGain;  // [A] B0
  double tau_p = 0.1;                                 // error filter time constant, s [P, Sec. 5.2]
  double sigma0 = 4.0;                                // initial sigma [P, Sec. 5.1]
  double anneal_eta = 0.25;                           // eq 48 eta [P, Sec. 5.1]
  double anneal_a = 2.0;                              // eq 48 a [P]
  double tau_c = 50.0;                                // 1/eta_c of eq 29, s [P, Sec. 5.2]
  double tau_m = 200.0;                               // 1/eta_M of eq 30, s [P, Sec. 5.2]
  double init_m_theta = 0.25;    // initial M_i theta-theta, rad^2 [A] B1 (B0: 1, paper: pi^2)
  double init_m_omega = 4.0;     // initial M_i omega-omega, (rad/s)^2 [A] B0 (paper: 16)
  bool prior_angle_only = true;  // eq 28 on the angle only [A] B1
  double m_floor = 1e-2;         // eigenvalue floor of M_i [A] SPEC 5.5
  // Learning-rate schedule [A] B1: once `learned_streak` consecutive trials
  // had upright time >= success_time, the dynamics rate is multiplied by
  // learned_rate_scale for the rest of the run (1 = off).
  int learned_streak = 3;
  double success_time = 10.0;  // s [SPEC 8]
  double learned_rate_scale = 0.1;
  // Initial models [A] SPEC 8 (Fig. 5, "exact initial models plus learning"):
  // instead of SPEC 5.2's random a21 and SPEC 5.3's zero reward weights, start
  // from the exact local models of SPEC 5.7 -- even modules the bottom
  // (theta_c = 0: a21 = -g/l, a22 = -mu/(m l^2), b = 1/(m l^2), k = 0; reward
  // -cos t ~ -1 + t^2/2), odd modules the top (theta_c = pi: a21 = +g/l;
  // reward cos t ~ 1 - t^2/2), of the first condition; centres c_i =
  // (theta_c, 0). Learning then proceeds as usual. false: random models.
  bool exact_init = false;
  // Oracle baselines (issue 13; not in the paper). Not parameters: the
  // registered agent sets them ("mlqc-oracle", "mlqc-exact"; runner/registry.cc).
  // Module i serves condition ModuleCondition(i) = floor(i C / n) of the
  // task's C conditions (TaskInfo::num_conditions) and region i % 2 (even:
  // bottom, odd: top).
  //  oracle_condition: eq 21's responsibility is restricted to the modules of
  //    the trial's true condition (the others get lambda = 0) [A]: what MLQC
  //    reaches when the context need not be inferred. Needs n >= C.
  //  exact_models: every module starts from the exact local models (SPEC 5.7)
  //    of its region and condition, and eqs 39-40 are not learned [A]; the
  //    centres, shapes (eqs 29-30) and responsibilities adapt as usual: what
  //    MLQC's linear-quadratic controllers reach with perfect models.
  bool oracle_condition = false;
  bool exact_models = false;

  std::string Validate() const;
  // The parameters by configuration name (core/util/params.h). The preset
  // (PaperOptions() ... below) is not a parameter: it picks the base values.
  static constexpr auto Params() {
    using O = MlqcOptions;
    return std::tuple{Param("modules", &O::modules),
                      Param("tau", &O::tau),
                      Param("riccati_interval", &O::riccati_interval),
                      Param("fallback_zero", &O::fallback_zero),
                      Param("dyn_rule", &O::dyn_rule),
                      Param("dyn_eta", &O::dyn_eta),
                      Param("rew_rule", &O::rew_rule),
                      Param("rew_eta", &O::rew_eta),
                      Param("forget_time", &O::forget_time),
                      Param("init_cov", &O::init_cov),
                      Param("learn_b", &O::learn_b),
                      Param("learn_r", &O::learn_r),
                      Param("b_floor", &O::b_floor),
                      Param("torque_scale", &O::torque_scale),
                      Param("a21_range", &O::a21_range),
                      Param("b_init_random", &O::b_init_random),
                      Param("torque_noise", &O::torque_noise),
                      Param("error_filter", &O::error_filter),
                      Param("tau_p", &O::tau_p),
                      Param("sigma0", &O::sigma0),
                      Param("anneal_eta", &O::anneal_eta),
                      Param("anneal_a", &O::anneal_a),
                      Param("tau_c", &O::tau_c),
                      Param("tau_m", &O::tau_m),
                      Param("init_m_theta", &O::init_m_theta),
                      Param("init_m_omega", &O::init_m_omega),
                      Param("prior_angle_only", &O::prior_angle_only),
                      Param("m_floor", &O::m_floor),
                      Param("learned_streak", &O::learned_streak),
                      Param("success_time", &O::success_time),
                      Param("learned_rate_scale", &O::learned_rate_scale),
                      Param("exact_init", &O::exact_init)};
  }
};

// The MLQC of Figure 8 as sweeps/figure8.json sets it (SPEC 8, Fig. 8): b
// learned, torque noise, eq 21's sigma annealed, the dynamics by covariance
// RLS with forgetting over 10 s. For the benchmarks and tests that step it
// outside a sweep; tests/runner/sweep_test.cc checks it against the file.
inline MlqcOptions Figure8Mlqc(int modules = 4) {
  MlqcOptions o;
  o.modules = modules;
  o.learn_b = true;
  o.torque_noise = 1.0;
  o.torque_scale = 0.2;
  o.sigma0 = 10;
  o.anneal_eta = 0.1;
  o.dyn_rule = LearningRule::kRlsForget;
  o.forget_time = 10;
  return o;
}

MlqcOptions PaperOptions();  // SPEC 5.2-5.5 read literally (does not learn, SPEC 5.8)
MlqcOptions B0Options();     // SPEC 5.8 B0
MlqcOptions B1Options();     // SPEC 5.8 B1 (== MlqcOptions{})
// B2 = B1 with (i) the dynamics (eq 39) learned by weighted RLS with
// forgetting 1 - dt/20 s and initial covariance 100 I, SPEC 5.2's own [A]
// reading (B0/B1's NLMS came from the literal "scaling the error by lambda"),
// so B1's learning-rate cut has no effect; (ii) tau_p = 0.05 s in eq 27 for
// Sec. 5.1's task (SPEC 5.5 [A]: the paper gives 0.1 s for Sec. 5.2 only).
// Found by the search of sweeps/search/ (issue 4): MLQC(2) 38/40 seeds.
MlqcOptions B2Options();

// One module's parameters (read access for snapshots, figures and tests).
struct MlqcModule {
  double theta_c = 0;              // linearisation angle (SPEC 5.1)
  Eigen::Vector4d wd;              // dynamics (a21, a22, b * torque_scale^-1 ..., k): see b()
  Eigen::Matrix<double, 7, 1> wr;  // reward weights on psi
  Eigen::Vector2d c;               // spatial centre (eq 29)
  Eigen::Matrix2d M;               // spatial shape (eq 30)
  double E = 0;                    // filtered prediction error (eq 27)
  bool ctrl_valid = false;         // a valid Riccati solution is in use
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  Eigen::Vector2d xv = Eigen::Vector2d::Zero();
  double R_used = 0.1;  // R_i of the controller in use
  double b_used = 1.0;  // b_i of the controller in use
  // Eq 45's factor -(b_used / R_used), divided once per Riccati solve, not
  // once per step (the same quotient of the same operands: the same bits).
  double gain_used = -(1.0 / 0.1);
};

class MlqcAgent {
 public:
  using Options = MlqcOptions;

  MlqcAgent(const MlqcOptions& options, const TaskInfo& task, uint64_t seed);

  void BeginTrial(int trial);
  // The trial's true condition (PendulumRun tells it after each reset); only
  // oracle_condition reads it.
  void TellCondition(int condition) {
    condition_ = condition;
    for (int i = 0; i < o_.modules; ++i) {
      off_[i] = o_.oracle_condition && ModuleCondition(i) != condition_;
    }
  }
  // The condition module i serves under oracle_condition and exact_models.
  int ModuleCondition(int i) const { return i * task_.num_conditions / o_.modules; }
  // Torque for state x (before clipping by the env; already clipped to Tmax).
  double Act(const PendulumState& x);
  // The step's observation: state x, applied torque T, observed thdd = f_w(x, T), reward r.
  void Observe(const PendulumState& x, double torque, double thdd, double reward);
  void Observe(const PendulumState& x, double torque, double thdd, double reward,
               const PendulumState& /*next*/) {
    Observe(x, torque, thdd, reward);
  }
  // upright_time of the finished trial, s.
  void EndTrial(double upright_time);

  // Metrics of the trial in progress (PendulumRun calls these before EndTrial):
  // sigma, riccati_fail_fraction, learned; per module a21, a22, b, k, R,
  // centre_theta, Q_tt (reward curvature), ctrl_valid.
  void TrialScalars(std::vector<NamedValue>* out) const;
  void ModuleScalars(int i, std::vector<NamedValue>* out) const;
  // Snapshot kind "model" per module, in the layout of core/pendulum/mlqc_snapshot.h.
  std::vector<SnapshotKind> snapshot_kinds() const { return {kModelSnapshot}; }
  void Snapshot(int trial, std::vector<ModuleSnapshot>* out) const;

  int num_modules() const { return o_.modules; }
  std::span<const double> responsibilities() const {  // posterior of the last step
    return {lambda_.data(), static_cast<size_t>(o_.modules)};
  }
  const MlqcModule& module(int i) const {
    SyncRewards();
    return mods_[i];
  }
  // Model coefficients in physical units.
  double a21(int i) const { return mods_[i].wd(0); }
  double a22(int i) const { return mods_[i].wd(1); }
  double b(int i) const;
  double k(int i) const { return mods_[i].wd(3); }
  Eigen::Matrix2d Q(int i) const;
  Eigen::Vector2d q(int i) const;
  double Ri(int i) const;
  // Predicted thdd_i at (th, w, T) (th global, wrapped into module coordinates).
  double PredictAccel(int i, double theta, double omega, double torque) const;
  double PredictReward(int i, double theta, double omega, double torque) const;

  double sigma() const { return sigma_; }
  bool learned() const { return learned_; }
  // Riccati solves and failures (no stabilising solution or singular eq 43) this trial.
  int solves() const { return solves_; }
  int failures() const { return failures_; }
  // Test hooks: set a module's models exactly (and freeze learning).
  void SetModel(int i, double theta_c, double a21, double a22, double b, double k,
                const Eigen::Matrix<double, 7, 1>& wr);
  void set_frozen(bool frozen) { frozen_ = frozen; }
  void set_centre(int i, double theta) {
    mods_[i].c(0) = theta;
    step_valid_ = false;
  }
  void set_error(int i, double e) { mods_[i].E = e; }
  // lambda at x from the current E_i and the spatial prior (eqs 21, 28).
  void Responsibilities(const PendulumState& x, double* lambda) const;
  void set_sigma(double s) { SetSigma(s); }

 private:
  void SolveAll();
  bool SolveModule(int i);
  // sigma and eq 21's 1 / (2 sigma^2) with it (the quotient once per change,
  // not per step: sigma changes between trials, eq 48).
  void SetSigma(double s) {
    sigma_ = s;
    inv2s2_ = 1.0 / (2 * sigma_ * sigma_);
  }
  void Recentre(int i, double new_centre);
  double LocalTheta(int i, double theta) const { return WrapAngle(theta - mods_[i].theta_c); }
  // The regressors and the prediction from the local angle t = LocalTheta(i, theta).
  Eigen::Vector4d PhiLocal(double t, double omega, double torque) const;
  Eigen::Matrix<double, 7, 1> PsiLocal(double t, double omega, double torque) const;
  double PredictAccelLocal(int i, double t, double omega, double torque) const;
  // The wrapped offset d0 = wrap(theta - c_i) and the log of eq 28's prior at x.
  double LogPrior(int i, const PendulumState& x, double* d0) const;
  // Responsibilities from each module's LogPrior (eq 21).
  void ResponsibilitiesFromPrior(const double* log_prior, double* lambda) const;
  // Fills the step cache below for state x.
  void CacheStep(const PendulumState& x);

  // Copies each reward learner's w into mods_[i].wr if a sample or a
  // re-centring came since the last copy (the learner solves for w then).
  void SyncRewards() const;

  MlqcOptions o_;
  TaskInfo task_;
  Rng rng_;
  // mutable: wr is brought up to date (SyncRewards) by the const readers.
  mutable std::vector<MlqcModule> mods_;
  mutable bool reward_stale_ = false;
  std::vector<WeightedLearner<4>> dyn_;
  std::vector<WeightedLearner<7>> rew_;
  std::vector<double> lambda_;      // posterior of the last step
  std::vector<double> lambda_act_;  // prior used for the last control
  std::vector<double> scratch_;
  // The step cache: what Act computes at x(t) per module and Observe needs
  // again at the same x(t), with theta_c, c_i and M_i unchanged in between
  // (they change in Observe's updates, BeginTrial's re-centring and the test
  // hooks, which all invalidate it): the local angle, d0 and LogPrior.
  std::vector<double> step_local_theta_, step_d0_, step_log_prior_;
  PendulumState step_x_;
  bool step_valid_ = false;
  double sigma_ = 0;
  double inv2s2_ = 0;  // 1 / (2 sigma_^2)
  // The rates dt / tau_p, dt / tau_c, dt / tau_m of eqs 27, 29 and 30 (both
  // fixed for the run): divided once, not at every step.
  double rate_p_ = 0, rate_c_ = 0, rate_m_ = 0;
  // oracle_condition: off_[i] says module i serves another condition than the
  // trial's (lambda_i = 0; TellCondition sets it, not eq 21 at every step).
  std::array<bool, 64> off_{};
  double err_sum_ = 0;  // sum over the trial of |thdd - mixture prediction|
  int steps_ = 0;
  int steps_since_solve_ = 0;
  int solve_every_ = 100;
  int solves_ = 0, failures_ = 0;
  int streak_ = 0;
  bool learned_ = false;
  bool frozen_ = false;
  int condition_ = 0;
};
static_assert(PendulumAgentType<MlqcAgent>);

}  // namespace mmrl::pendulum
