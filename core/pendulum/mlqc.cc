#include "core/pendulum/mlqc.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/fast_math.h"

namespace mmrl::pendulum {

std::string MlqcOptions::Validate() const {
  // Each message names the one field it is about.
  if (modules < 1 || modules > 64) return "modules must be in 1..64";
  if (!(tau > 0)) return "tau must be positive";
  if (!(riccati_interval > 0)) return "riccati_interval must be positive";
  if (!(dyn_eta >= 0)) return "dyn_eta must be non-negative";
  if (!(rew_eta >= 0)) return "rew_eta must be non-negative";
  if (!(forget_time > 0)) return "forget_time must be positive";
  if (!(init_cov > 0)) return "init_cov must be positive";
  if (!(b_floor >= 0)) return "b_floor must be non-negative";
  if (!(torque_scale > 0)) return "torque_scale must be positive";
  if (!(a21_range >= 0)) return "a21_range must be non-negative";
  if (!(torque_noise >= 0)) return "torque_noise must be non-negative";
  if (!(tau_p > 0)) return "tau_p must be positive";
  if (!(sigma0 > 0)) return "sigma0 must be positive";
  if (!(anneal_eta >= 0 && anneal_eta <= 1)) return "anneal_eta must be in [0, 1]";
  if (!(anneal_a >= 0)) return "anneal_a must be non-negative";
  if (!(tau_c > 0)) return "tau_c must be positive";
  if (!(tau_m > 0)) return "tau_m must be positive";
  if (!(init_m_theta > 0)) return "init_m_theta must be positive";
  if (!(init_m_omega > 0)) return "init_m_omega must be positive";
  if (!(m_floor > 0)) return "m_floor must be positive";
  if (learned_streak < 1) return "learned_streak must be at least 1";
  if (std::isnan(success_time)) return "success_time must be a number";
  if (!(learned_rate_scale >= 0)) return "learned_rate_scale must be non-negative";
  return "";
}

MlqcOptions B1Options() { return MlqcOptions{}; }

MlqcOptions B2Options() {
  MlqcOptions o;
  o.dyn_rule = LearningRule::kRlsForget;  // eq 39 by RLS, forgetting 1 - dt/20 s [A] SPEC 5.2
  o.tau_p = 0.05;                         // eq 27, Sec. 5.1's task [A] SPEC 5.5
  return o;
}

MlqcOptions B0Options() {
  MlqcOptions o;
  o.init_m_theta = 1.0;
  o.prior_angle_only = false;
  o.learned_rate_scale = 1.0;
  return o;
}

MlqcOptions PaperOptions() {
  MlqcOptions o;
  o.tau = 1.0;
  o.dyn_rule = LearningRule::kRlsForget;
  o.rew_rule = LearningRule::kRlsForget;
  o.learn_b = true;
  o.learn_r = true;
  o.error_filter = ErrorFilter::kLiteral;
  o.init_m_theta = kPi * kPi;
  o.init_m_omega = 16.0;
  o.prior_angle_only = false;
  o.learned_rate_scale = 1.0;
  return o;
}

MlqcAgent::MlqcAgent(const MlqcOptions& options, const TaskInfo& task, uint64_t seed)
    : o_(options), task_(task), rng_(seed) {
  MMRL_CHECK(o_.Validate().empty(), o_.Validate());
  SetSigma(options.sigma0);
  TellCondition(0);
  const int n = o_.modules;
  mods_.resize(n);
  lambda_.assign(n, 1.0 / n);
  lambda_act_.assign(n, 1.0 / n);
  scratch_.assign(n, 0.0);
  step_local_theta_.assign(n, 0.0);
  step_d0_.assign(n, 0.0);
  step_log_prior_.assign(n, 0.0);
  const LearnerOptions dyn{o_.dyn_rule, o_.dyn_eta, o_.forget_time, o_.init_cov};
  // The reward model's w is read at each Riccati solve (eq 42), not per
  // step: its RLS keeps the information form (core/pendulum/learner.h).
  const LearnerOptions rew{o_.rew_rule, o_.rew_eta, o_.forget_time, o_.init_cov, true};
  for (int i = 0; i < n; ++i) {
    MlqcModule& m = mods_[i];
    // Draw order is fixed: centre angle, a21, b.
    m.c = Eigen::Vector2d((2 * rng_.Uniform() - 1) * kPi, 0.0);
    m.theta_c = m.c(0);
    m.M << o_.init_m_theta, 0, 0, o_.init_m_omega;
    const double a21 = (2 * rng_.Uniform() - 1) * o_.a21_range;
    const double ub = rng_.Uniform();
    const double b = o_.b_init_random ? 0.5 + ub : task_.b;
    m.wd = Eigen::Vector4d(a21, 0.0, b / o_.torque_scale, 0.0);
    m.wr.setZero();
    m.wr(6) = -0.5 * task_.R;
    if (o_.exact_init || o_.exact_models) {
      // SPEC 5.7's exact local models (SPEC 8, Fig. 5) [A]: even i bottom, odd i top;
      // of the first condition (exact_init) or of the module's (exact_models).
      // The random draws above still happen, so every later draw is unchanged.
      const bool top = i % 2 == 1;
      const int c = o_.exact_models ? ModuleCondition(i) : 0;
      const double g_over_l = task_.cond_g_over_l[c];
      m.theta_c = top ? kPi : 0.0;
      m.c = Eigen::Vector2d(m.theta_c, 0.0);
      m.wd = Eigen::Vector4d(top ? g_over_l : -g_over_l, -task_.cond_damping[c],
                             task_.cond_b[c] / o_.torque_scale, 0.0);
      // r = -cos th - R T^2 / 2 (eq 47) to second order in t = th - theta_c.
      m.wr(0) = top ? 1.0 : -1.0;
      m.wr(3) = top ? -0.5 : 0.5;
    }
    dyn_.emplace_back(dyn, m.wd);
    rew_.emplace_back(rew, m.wr);
  }
  solve_every_ = std::max(1, static_cast<int>(o_.riccati_interval / task_.dt + 0.5));
  rate_p_ = task_.dt / o_.tau_p;
  rate_c_ = task_.dt / o_.tau_c;
  rate_m_ = task_.dt / o_.tau_m;
}

double MlqcAgent::b(int i) const {
  // An exact model holds its own condition's b (the task value is condition 0's).
  return o_.learn_b || o_.exact_models ? std::max(mods_[i].wd(2) * o_.torque_scale, o_.b_floor)
                                       : task_.b;
}

void MlqcAgent::SyncRewards() const {
  if (!reward_stale_) return;
  for (int i = 0; i < o_.modules; ++i) {
    mods_[i].wr = rew_[i].w();
    if (!o_.learn_r) mods_[i].wr(6) = -0.5 * task_.R;
  }
  reward_stale_ = false;
}

Eigen::Matrix2d MlqcAgent::Q(int i) const {
  SyncRewards();
  const auto& w = mods_[i].wr;
  Eigen::Matrix2d q;
  q << -2 * w(3), -w(4), -w(4), -2 * w(5);
  return q;
}

Eigen::Vector2d MlqcAgent::q(int i) const {
  SyncRewards();
  return {mods_[i].wr(1), mods_[i].wr(2)};
}

double MlqcAgent::Ri(int i) const {
  SyncRewards();
  return o_.learn_r ? std::max(-2 * mods_[i].wr(6), 1e-3) : task_.R;
}

Eigen::Vector4d MlqcAgent::PhiLocal(double t, double omega, double torque) const {
  return {t, omega, o_.learn_b ? torque * o_.torque_scale : 0.0, 1.0};
}

Eigen::Matrix<double, 7, 1> MlqcAgent::PsiLocal(double t, double omega, double torque) const {
  Eigen::Matrix<double, 7, 1> psi;
  psi << 1, t, omega, t * t, t * omega, omega * omega, o_.learn_r ? torque * torque : 0.0;
  return psi;
}

double MlqcAgent::PredictAccelLocal(int i, double t, double omega, double torque) const {
  const auto& w = mods_[i].wd;
  return w(0) * t + w(1) * omega + b(i) * torque + w(3);
}

double MlqcAgent::PredictAccel(int i, double theta, double omega, double torque) const {
  return PredictAccelLocal(i, LocalTheta(i, theta), omega, torque);
}

double MlqcAgent::PredictReward(int i, double theta, double omega, double torque) const {
  Eigen::Matrix<double, 7, 1> psi = PsiLocal(LocalTheta(i, theta), omega, torque);
  psi(6) = torque * torque;
  SyncRewards();
  Eigen::Matrix<double, 7, 1> w = mods_[i].wr;
  if (!o_.learn_r) w(6) = -0.5 * task_.R;
  return w.dot(psi);
}

void MlqcAgent::SetModel(int i, double theta_c, double a21, double a22, double bb, double kk,
                         const Eigen::Matrix<double, 7, 1>& wr) {
  SyncRewards();
  MlqcModule& m = mods_[i];
  m.theta_c = theta_c;
  m.c(0) = theta_c;
  m.wd = Eigen::Vector4d(a21, a22, bb / o_.torque_scale, kk);
  m.wr = wr;
  step_valid_ = false;
  dyn_[i].set_w(m.wd);
  rew_[i].set_w(m.wr);
}

// Re-centring by the wrapped shift D = wrap(new - old) (SPEC 5.8 pitfalls):
// old local angle t = t' + D, so phi = T phi' with T the affine map below.
void MlqcAgent::Recentre(int i, double new_centre) {
  MlqcModule& m = mods_[i];
  const double d = WrapAngle(new_centre - m.theta_c);
  if (d == 0) return;
  Eigen::Matrix4d td = Eigen::Matrix4d::Identity();
  td(0, 3) = d;  // t = t' + d * 1
  dyn_[i].Transform(td);
  // psi = (1, t, w, t^2, t w, w^2, T^2) with t = t' + d.
  Eigen::Matrix<double, 7, 7> tr = Eigen::Matrix<double, 7, 7>::Identity();
  tr(1, 0) = d;      // t = t' + d
  tr(3, 0) = d * d;  // t^2 = t'^2 + 2 d t' + d^2
  tr(3, 1) = 2 * d;
  tr(4, 2) = d;  // t w = t' w + d w
  rew_[i].Transform(tr);
  m.wd = dyn_[i].w();
  reward_stale_ = true;  // m.wr from rew_[i] when next read
  m.xv(0) -= d;
  m.theta_c = WrapAngle(m.theta_c + d);
  step_valid_ = false;
}

bool MlqcAgent::SolveModule(int i) {
  MlqcModule& m = mods_[i];
  Care2Problem p;
  p.a21 = m.wd(0);
  p.a22 = m.wd(1);
  p.b = b(i);
  p.Q = Q(i);
  p.R = Ri(i);
  p.tau = o_.tau;
  const Care2Solution s = SolveCare2(p);
  Eigen::Vector2d xv;
  Eigen::Matrix2d A;
  A << 0, 1, p.a21, p.a22;
  if (s.status != CareStatus::kOk ||
      !ValueCentre(A, s.P, p.Q, q(i), Eigen::Vector2d(0, m.wd(3)), &xv)) {
    if (o_.fallback_zero) m.ctrl_valid = false;
    return false;
  }
  m.P = s.P;
  m.xv = xv;
  m.R_used = p.R;
  m.b_used = p.b;
  m.gain_used = -(m.b_used / m.R_used);
  m.ctrl_valid = true;
  return true;
}

void MlqcAgent::SolveAll() {
  SyncRewards();
  for (int i = 0; i < o_.modules; ++i) {
    ++solves_;
    if (!SolveModule(i)) ++failures_;
  }
  steps_since_solve_ = 0;
}

void MlqcAgent::BeginTrial(int /*trial*/) {
  solves_ = failures_ = 0;
  err_sum_ = 0;
  steps_ = 0;
  for (int i = 0; i < o_.modules; ++i) {
    mods_[i].E = 0;  // [A] the error filter restarts with every trial
    Recentre(i, mods_[i].c(0));
  }
  SolveAll();
}

double MlqcAgent::LogPrior(int i, const PendulumState& x, double* d0_out) const {
  const MlqcModule& m = mods_[i];
  const double d0 = WrapAngle(x.theta - m.c(0));
  *d0_out = d0;
  if (o_.prior_angle_only) return -0.5 * d0 * d0 / m.M(0, 0);
  const double d1 = x.omega - m.c(1);
  const double det = m.M(0, 0) * m.M(1, 1) - m.M(0, 1) * m.M(1, 0);
  return -0.5 * (m.M(1, 1) * d0 * d0 - 2 * m.M(0, 1) * d0 * d1 + m.M(0, 0) * d1 * d1) / det;
}

void MlqcAgent::Responsibilities(const PendulumState& x, double* lambda) const {
  double log_prior[64], d0;
  for (int i = 0; i < o_.modules; ++i) log_prior[i] = LogPrior(i, x, &d0);
  ResponsibilitiesFromPrior(log_prior, lambda);
}

void MlqcAgent::ResponsibilitiesFromPrior(const double* log_prior, double* lambda) const {
  const int n = o_.modules;
  const double inv2s2 = inv2s2_;  // 1 / (2 sigma^2)
  const bool oracle = o_.oracle_condition;
  // exp(lambda_i - mx) by FastExp (core/util/fast_math.h): within 2 ulp of
  // DetExp (relative 4.4e-16), on a chain of about half DetExp's length. The
  // module at the maximum has exp(0) = 1 exactly (FastExp(0) is 1), so it
  // needs no exponential: for n = 2, one per call.
  if (n == 2 && !oracle) {
    // The loops below for two modules, in registers (their reload of lambda
    // as a pair just after two single stores waited for the stores).
    const double l0 = log_prior[0] - mods_[0].E * inv2s2;  // eq 21 with the prior of eq 28 [A]
    const double l1 = log_prior[1] - mods_[1].E * inv2s2;
    const double mx = std::max(std::max(-1e300, l0), l1);
    const double e0 = l0 == mx ? 1.0 : FastExp(l0 - mx);
    const double e1 = l1 == mx ? 1.0 : FastExp(l1 - mx);
    double sum = 0;
    sum += e0;
    sum += e1;
    lambda[0] = e0 / sum;
    lambda[1] = e1 / sum;
    return;
  }
  double l[64];
  double mx = -1e300;
  for (int i = 0; i < n; ++i) {
    if (oracle && off_[i]) continue;            // lambda_i = 0 below
    l[i] = log_prior[i] - mods_[i].E * inv2s2;  // eq 21 with the prior of eq 28 [A]
    mx = std::max(mx, l[i]);
  }
  double sum = 0;
  if (n >= 4) {
    double w[64];
    for (int i = 0; i < n; ++i) w[i] = oracle && off_[i] ? 0.0 : l[i] - mx;
    FastExpN(w, w, n);
    for (int i = 0; i < n; ++i) {
      if (!(oracle && off_[i])) sum += w[i];
    }
    // One reciprocal for the n quotients (each within 1 ulp of lambda_i / sum).
    const double inv_sum = 1 / sum;
    for (int i = 0; i < n; ++i) lambda[i] = (oracle && off_[i] ? 0.0 : w[i]) * inv_sum;
  } else {
    double e[4];
    for (int i = 0; i < n; ++i) {
      if (oracle && off_[i]) {
        e[i] = 0;
        continue;
      }
      e[i] = l[i] == mx ? 1.0 : FastExp(l[i] - mx);
      sum += e[i];
    }
    for (int i = 0; i < n; ++i) lambda[i] = e[i] / sum;
  }
}

void MlqcAgent::CacheStep(const PendulumState& x) {
  for (int i = 0; i < o_.modules; ++i) {
    step_local_theta_[i] = LocalTheta(i, x.theta);
    step_log_prior_[i] = LogPrior(i, x, &step_d0_[i]);
  }
  step_x_ = x;
  step_valid_ = true;
}

double MlqcAgent::Act(const PendulumState& x) {
  if (steps_since_solve_ >= solve_every_) SolveAll();
  CacheStep(x);
  ResponsibilitiesFromPrior(step_log_prior_.data(), lambda_act_.data());
  double u = 0;
  for (int i = 0; i < o_.modules; ++i) {
    const MlqcModule& m = mods_[i];
    if (!m.ctrl_valid) continue;
    const double e0 = step_local_theta_[i] - m.xv(0);  // xv may lie outside (-pi, pi]
    const double e1 = x.omega - m.xv(1);
    const double ui = m.gain_used * (m.P(1, 0) * e0 + m.P(1, 1) * e1);  // eq 45
    u += lambda_act_[i] * ui;                                           // eq 46
  }
  if (o_.torque_noise > 0) u += o_.torque_noise * rng_.Normal();
  return std::clamp(u, -task_.t_max, task_.t_max);
}

void MlqcAgent::Observe(const PendulumState& x, double torque, double thdd, double reward) {
  const int n = o_.modules;
  const double dt = task_.dt;
  // The rates of eqs 27, 29 and 30 per step (dt / tau, as the updates below
  // would compute them for every module; divided in the constructor).
  const double rate_p = rate_p_, rate_c = rate_c_, rate_m = rate_m_;
  // Act's values at x, unless x is another state (the bits decide).
  if (!step_valid_ || std::bit_cast<uint64_t>(x.theta) != std::bit_cast<uint64_t>(step_x_.theta) ||
      std::bit_cast<uint64_t>(x.omega) != std::bit_cast<uint64_t>(step_x_.omega)) {
    CacheStep(x);
  }
  // Prediction errors and the error filter (eqs 26-27).
  for (int i = 0; i < n; ++i) {
    const double e = thdd - PredictAccelLocal(i, step_local_theta_[i], x.omega, torque);
    scratch_[i] = e;
    MlqcModule& m = mods_[i];
    if (o_.error_filter == ErrorFilter::kLiteral) {
      m.E += dt * (-m.E / o_.tau_p + e * e);
    } else {
      m.E += rate_p * (-m.E + e * e);
    }
  }
  ResponsibilitiesFromPrior(step_log_prior_.data(), lambda_.data());  // posterior
  double mix = 0;
  for (int i = 0; i < n; ++i) mix += lambda_[i] * (thdd - scratch_[i]);
  err_sum_ += std::abs(thdd - mix);
  ++steps_;
  ++steps_since_solve_;
  step_valid_ = false;  // c_i and M_i change below
  if (frozen_) return;
  const double rate = learned_ ? o_.learned_rate_scale : 1.0;
  for (int i = 0; i < n; ++i) {
    MlqcModule& m = mods_[i];
    const double lam = lambda_[i];
    if (!o_.exact_models) {
      // Dynamics (SPEC 5.2): a held b moves its term into the target.
      const double y = o_.learn_b ? thdd : thdd - task_.b * torque;
      dyn_[i].Update(PhiLocal(step_local_theta_[i], x.omega, torque), y, lam, dt, rate);
      m.wd = dyn_[i].w();
      // A learned b is floored where it is used (b()), not in the estimate:
      // clipping an RLS estimate biases every later fit.
      if (!o_.learn_b) m.wd(2) = task_.b / o_.torque_scale;
      // Reward (SPEC 5.3).
      const double yr = o_.learn_r ? reward : reward + 0.5 * task_.R * torque * torque;
      rew_[i].Update(PsiLocal(step_local_theta_[i], x.omega, torque), yr, lam, dt);
      reward_stale_ = true;  // m.wr from rew_[i] when next read (SyncRewards)
    }
    // Centre and shape (eqs 29-30).
    const double d0 = step_d0_[i];  // wrap(theta - c_i), c_i as in Act
    const double d1 = x.omega - m.c(1);
    m.c(0) = WrapAngle(m.c(0) + rate_c * lam * d0);
    m.c(1) += rate_c * lam * d1;
    const double g = rate_m * lam;
    m.M(0, 0) += g * (d0 * d0 - m.M(0, 0));
    m.M(0, 1) += g * (d0 * d1 - m.M(0, 1));
    m.M(1, 1) += g * (d1 * d1 - m.M(1, 1));
    m.M(1, 0) = m.M(0, 1);
    // Eigenvalue floor of the symmetric 2x2 M (SPEC 5.5): the smaller
    // eigenvalue lo = half - sqrt(max(0, half^2 - det)) is below the floor
    // iff half - floor < 0 or (half - floor)^2 < half^2 - det, tested without
    // the square root. The same decision except within a few ulp of
    // lo = floor, where the projection below moves M by that much.
    const double tr = m.M(0, 0) + m.M(1, 1);
    const double det = m.M(0, 0) * m.M(1, 1) - m.M(0, 1) * m.M(0, 1);
    const double half = 0.5 * tr;
    const double gap = half - o_.m_floor;
    if (gap < 0 || gap * gap < half * half - det) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es;
      es.computeDirect(m.M);
      const Eigen::Vector2d ev = es.eigenvalues().cwiseMax(o_.m_floor);
      m.M = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
      m.M(1, 0) = m.M(0, 1);
    }
  }
}

void MlqcAgent::EndTrial(double upright_time) {
  // Eq 48: sigma_{k+1} = eta a E_k + (1 - eta) sigma_k, E_k the mean |error| [A].
  const double ek = steps_ > 0 ? err_sum_ / steps_ : 0.0;
  const double sigma = o_.anneal_eta * o_.anneal_a * ek + (1 - o_.anneal_eta) * sigma_;
  SetSigma(std::max(sigma, 1e-6));  // keeps 1/sigma^2 finite (never binding in practice)
  streak_ = upright_time >= o_.success_time ? streak_ + 1 : 0;
  if (streak_ >= o_.learned_streak) learned_ = true;
}

}  // namespace mmrl::pendulum

namespace mmrl::pendulum {

void MlqcAgent::TrialScalars(std::vector<NamedValue>* out) const {
  out->push_back({"sigma", sigma_});
  out->push_back(
      {"riccati_fail_fraction", solves_ > 0 ? static_cast<double>(failures_) / solves_ : 0.0});
  out->push_back({"learned", learned_ ? 1.0 : 0.0});
}

void MlqcAgent::ModuleScalars(int i, std::vector<NamedValue>* out) const {
  const MlqcModule& m = mods_[i];
  out->push_back({"a21", a21(i)});
  out->push_back({"a22", a22(i)});
  out->push_back({"b", b(i)});
  out->push_back({"k", k(i)});
  out->push_back({"R", Ri(i)});
  out->push_back({"centre_theta", m.c(0)});
  out->push_back({"Q_tt", Q(i)(0, 0)});
  out->push_back({"ctrl_valid", m.ctrl_valid ? 1.0 : 0.0});
}

void MlqcAgent::Snapshot(int trial, std::vector<ModuleSnapshot>* out) const {
  SyncRewards();
  for (int i = 0; i < o_.modules; ++i) {
    const MlqcModule& m = mods_[i];
    ModuleSnapshot s{trial, i, kModelSnapshot.kind, std::vector<double>(mlqc_model::kLength)};
    namespace mm = mlqc_model;
    double* v = s.values.data();
    v[mm::kThetaC] = m.theta_c;
    v[mm::kA21] = a21(i);
    v[mm::kA22] = a22(i);
    v[mm::kB] = b(i);
    v[mm::kK] = k(i);
    for (int j = 0; j < mm::kRewardWeights; ++j) v[mm::kWr + j] = m.wr(j);
    v[mm::kCentreTheta] = m.c(0);
    v[mm::kCentreOmega] = m.c(1);
    v[mm::kM00] = m.M(0, 0);
    v[mm::kM01] = m.M(0, 1);
    v[mm::kM11] = m.M(1, 1);
    v[mm::kCtrlValid] = m.ctrl_valid ? 1.0 : 0.0;
    v[mm::kP00] = m.P(0, 0);
    v[mm::kP01] = m.P(0, 1);
    v[mm::kP11] = m.P(1, 1);
    v[mm::kXvTheta] = m.xv(0);
    v[mm::kXvOmega] = m.xv(1);
    out->push_back(std::move(s));
  }
}

}  // namespace mmrl::pendulum
