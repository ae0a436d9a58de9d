#include "core/hunting/mmrl_discrete.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/hunting/mmrl_kernels.h"
#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/fast_math.h"
#include "core/util/gibbs.h"

namespace mmrl::hunting {

std::string MmrlOptions::Validate() const {
  if (modules < 1 || modules > MmrlAgent::kMaxModules) {
    return "modules must be in [1, " + std::to_string(MmrlAgent::kMaxModules) + "]";
  }
  if (!(gamma >= 0 && gamma < 1)) return "gamma must be in [0, 1)";
  if (!(beta >= 0 && beta < 1e6)) return "beta must be in [0, 1e6)";
  if (!(alpha >= 0 && alpha <= 1)) return "alpha must be in [0, 1]";
  if (!(eta_f > 0 && eta_f <= 1)) return "eta_f must be in (0, 1]";
  if (!(eta_r > 0 && eta_r <= 1)) return "eta_r must be in (0, 1]";
  if (!(eta_v > 0 && eta_v <= 1)) return "eta_v must be in (0, 1]";
  if (!(epsilon > 0 && epsilon < 1)) return "epsilon must be in (0, 1)";
  if (!(init_floor >= 0 && init_floor < 1e6)) return "init_floor must be in [0, 1e6)";
  return "";
}

MmrlAgent::MmrlAgent(const MmrlOptions& options, int num_states, uint64_t seed)
    : options_(options),
      num_states_(num_states),
      stride_(num_states % 4 == 1 ? num_states + 3 : num_states),
      rng_(seed),
      kernels_(BestMmrlKernels()),
      use_action_values_avx_(CpuHasAvx() && stride_ == kCells + 3) {
  const std::string err = options_.Validate();
  MMRL_CHECK(err.empty(), err);
  const size_t n = static_cast<size_t>(options_.modules);
  f_.assign(n * num_states_ * kNumActions * stride_, 0.0);
  scale_.assign(n * num_states_ * kNumActions, 1.0);
  r_.assign(n * num_states_ * kNumActions, 0.0);
  v_.assign(n * stride_, 0.0);
  // [A] SPEC 2.3.7: F_i(.|s,u) = normalise(U(0,1) + init_floor), drawn module by
  // module, state by state, action by action.
  for (size_t r = 0; r < f_.size() / stride_; ++r) {
    // r counts the rows in the draw order: module, then state, then action.
    const int module = static_cast<int>(r / (static_cast<size_t>(num_states_) * kNumActions));
    const int state = static_cast<int>(r / kNumActions % num_states_);
    const size_t row = Row(module, state, static_cast<int>(r % kNumActions));
    double sum = 0;
    for (int j = 0; j < num_states_; ++j) {
      f_[row + j] = rng_.Uniform() + options_.init_floor;
      sum += f_[row + j];
    }
    for (int j = 0; j < num_states_; ++j) f_[row + j] /= sum;
  }
  BeginTrial();
}

void MmrlAgent::BeginTrial() {
  const int n = options_.modules;
  for (int i = 0; i < n; ++i) {
    lambda_[i] = 1.0 / n;
    log_lambda_[i] = 0;  // log(1/n), up to the shared constant
    prior_[i] = 1;       // (1/n)^alpha, up to the shared factor
    likelihood_[i] = 0;
  }
}

void MmrlAgent::ActionValues(int state, double* q) const {
  if (options_.modules == 4) return ActionValuesN<4>(state, q);
  ActionValuesN<0>(state, q);
}

template <int kN>
void MmrlAgent::ActionValuesN(int state, double* q) const {
  const int n = kN > 0 ? kN : options_.modules;
  // With AVX and padded rows, the loops below in one kernel that keeps the
  // dot products in registers (mmrl_kernels.h): the same operations, bits.
  if (use_action_values_avx_ && n % 2 == 0) {
    return ActionValuesAvx(&f_[Row(0, state, 0)], v_.data(), n, &scale_[RowIndex(0, state, 0)],
                           &r_[static_cast<size_t>(state) * kNumActions],
                           static_cast<size_t>(num_states_) * kNumActions, lambda_, options_.gamma,
                           q);
  }
  for (int u = 0; u < kNumActions; ++u) q[u] = 0;
  // ev[i][u] = sum_s' F_i(s'|s,u) V_i(s'): the rows of every module at s are
  // one block (Row), the V_i one after the other.
  double ev[kMaxModules * kNumActions];
  kernels_.dot_modules(&f_[Row(0, state, 0)], v_.data(), stride_, n, ev);
  const double* scale = &scale_[RowIndex(0, state, 0)];  // the same block order as ev
  for (int i = 0; i < n; ++i) {
    const double* ri = &r_[(static_cast<size_t>(i) * num_states_ + state) * kNumActions];
    for (int u = 0; u < kNumActions; ++u) {
      const double ev_iu = scale[i * kNumActions + u] * ev[i * kNumActions + u];
      q[u] += lambda_[i] * (ri[u] + options_.gamma * ev_iu);  // eq 32
    }
  }
}

int MmrlAgent::Act(int state) {
  if (use_action_values_avx_ && options_.modules % 2 == 0) {
    // ActionValues and FastGibbsWeights in one AVX kernel (the same bits).
    double w[kNumActions];
    const double sum = GibbsWeightsAvx(
        &f_[Row(0, state, 0)], v_.data(), options_.modules, &scale_[RowIndex(0, state, 0)],
        &r_[static_cast<size_t>(state) * kNumActions],
        static_cast<size_t>(num_states_) * kNumActions, lambda_, options_.gamma, options_.beta, w);
    return SampleGibbsWeights(w, kNumActions, sum, rng_);  // eq 33
  }
  double q[kNumActions];
  ActionValues(state, q);
  // FastSampleGibbs, its four exps in one AVX register where the CPU has it
  // (the same bits), eq 33.
  double w[kNumActions];
  const double sum = GibbsWeightsBy(q, kNumActions, options_.beta, w,
                                    [this](const double* x, double* out, int count) {
                                      if (count == 4) return kernels_.fast_exp4(x, out);
                                      FastExpN(x, out, count);
                                    });
  return SampleGibbsWeights(w, kNumActions, sum, rng_);
}

void MmrlAgent::Update(const Transition& t) {
  if (options_.modules == 4) return UpdateN<4>(t);
  UpdateN<0>(t);
}

template <int kN>
void MmrlAgent::UpdateN(const Transition& t) {
  const int n = kN > 0 ? kN : options_.modules;
  // Responsibility with temporal prior, eqs 11, 21-22:
  //   lambda_i(t) = lambda_i(t-1)^alpha max(F_i(s'|s,u), epsilon) / sum_j (...),
  // with lambda_i(t-1)^alpha (prior_) made by the last Update (1 after BeginTrial).
  // Change of arithmetic (against exp(l_i - logsumexp l), l_i = alpha log
  // lambda_i + log max(F_i, epsilon)): the same ratio as a product of the
  // prior and the fit over their sum: no exp, no log between the transition
  // and lambda(t) (they are made for the next step, below, off the path to
  // the next action). Relative error within about 7 + n/2 ulp of lambda_i
  // (9 for n = 4): the prior's exp within 3 ulp of e^x (FastExpN,
  // core/util/fast_math.h: 2 of DetExp's, DetExp's own 1) in the numerator
  // and, weighted, in the sum, half an ulp for the product, each of the sum's
  // n - 1 additions and the quotient; none carried over:
  // log_lambda_ is updated in log space as before.
  // fit is zeroed: GCC at -O1 (the sanitizer build) cannot see that the loop
  // below fills the n entries DetLogN reads (-Wmaybe-uninitialized); by
  // unrolled stores, not the `= {}` GCC made a rep stos of (~6% of Update).
  double fit[kMaxModules];
#pragma GCC unroll 16
  for (double& x : fit) x = 0;
  double num[kMaxModules];
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double p = F(i, t.state, t.action, t.next_state);
    // Reported as a probability: a row kept as a scale times a vector
    // (mmrl_discrete.h) may round one ulp above 1 (1 + 2^-52 was seen), which
    // the coordinator's metrics rules rightly refuse; fit[] keeps p itself.
    likelihood_[i] = std::min(p, 1.0);
    fit[i] = std::max(p, options_.epsilon);
    num[i] = prior_[i] * fit[i];
    sum += num[i];  // >= epsilon: the largest prior is 1
  }
  for (int i = 0; i < n; ++i) lambda_[i] = num[i] / sum;

  // TD error of the responsibility-weighted value, eqs 18, 20, 37.
  double v_s = 0, v_next = 0;
  for (int i = 0; i < n; ++i) {
    v_s += lambda_[i] * V(i, t.state);
    if (!t.terminated) v_next += lambda_[i] * V(i, t.next_state);
  }
  const double delta = t.reward + options_.gamma * v_next - v_s;
  // The V_i first: the next Act's dot products load them a vector at a time,
  // which cannot take a scalar store's value before the store retires, and a
  // store retires only after every older instruction (the log and exp chain
  // below, placed last for that reason).
  for (int i = 0; i < n; ++i) {
    v_[static_cast<size_t>(i) * stride_ + t.state] += options_.eta_v * lambda_[i] * delta;
  }

  for (int i = 0; i < n; ++i) {
    const double li = lambda_[i];
    // F_i(j|s,u) += eta_f lambda_i (c(j,s') - F_i(j|s,u)), Section 3.1: with
    // F = scale G and k = eta_f lambda_i, (1 - k) scale G + k c(., s') is
    // scale' (G + (k / scale') c(., s')), scale' = scale - k scale: one
    // product and one entry. The row sum stays 1.
    // Change of arithmetic (against scaling the 49 entries, f -= k f, each
    // update): F_i(j|s,u) is the product scale G(j), rounded once; scale
    // carries the rounding of its updates (half an ulp each, as every entry
    // did), G(s') that of its additions (half an ulp of G(s') each): the same
    // F within a relative few ulp per update of the row, as the old iterates
    // were within that of exact arithmetic. Before scale' would fall below
    // kMinRowScale (2^-64; or reach 0 when k = 1) the row is folded back to
    // scale 1, G = scale' G + k c(., s'): G stays below ~2^64.
    const size_t row = RowIndex(i, t.state, t.action);
    double* gi = &f_[row * stride_];
    const double k = options_.eta_f * li;
    double& scale = scale_[row];
    const double next_scale = scale - k * scale;
    if (next_scale >= kMinRowScale) [[likely]] {
      gi[t.next_state] += k / next_scale;
      scale = next_scale;
    } else {
      for (int j = 0; j < num_states_; ++j) gi[j] *= next_scale;
      gi[t.next_state] += k;
      scale = 1;
    }
    double& ri = r_[(static_cast<size_t>(i) * num_states_ + t.state) * kNumActions + t.action];
    ri += options_.eta_r * li * (t.reward - ri);
  }

  // The log posterior, eqs 21-22 (log space, shifted to a maximum of 0), and
  // from it the next transition's prior lambda_i(t)^alpha: a chain of a log
  // and an exp that only the next Update waits for, after the model updates
  // (above) so that their stores retire without waiting for it.
  DetLogN(fit, fit, n);  // DetLog(max(F_i(s'|s,u), epsilon)), eq 21
  double lmax = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    log_lambda_[i] = options_.alpha * log_lambda_[i] + fit[i];
    lmax = log_lambda_[i] > lmax ? log_lambda_[i] : lmax;
  }
  for (int i = 0; i < n; ++i) {
    log_lambda_[i] -= lmax;
    prior_[i] = options_.alpha * log_lambda_[i];
  }
  // exp(alpha log lambda_i), eq 22: FastExpN's bits (core/util/fast_math.h).
  if (n == 4) {
    kernels_.fast_exp4(prior_, prior_);
  } else {
    FastExpN(prior_, prior_, n);
  }
}

void MmrlAgent::Snapshot(const HuntingDynamics& task, int trial,
                         std::vector<ModuleSnapshot>* out) const {
  for (int i = 0; i < options_.modules; ++i) {
    out->push_back(ValueSnapshot(*this, task, trial, i));
    ModuleSnapshot pred{trial, i, kPredictionSnapshot.kind, std::vector<double>(kCells, 0.0)};
    for (int c = 0; c < kCells; ++c) pred.values[c] = F(i, kFigure3State, kStay, c);
    out->push_back(std::move(pred));
  }
}

}  // namespace mmrl::hunting
