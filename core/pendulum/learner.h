// Responsibility-weighted on-line linear regression, the learning rule of
// MLQC's dynamic and reward models (SPEC 5.2, 5.3, 5.8). One learner fits
// y ~ w'phi from samples weighted by the module's responsibility lambda.
//
//   kLms        w += eta lambda e phi dt                      (literal reading)
//   kNlms       w += eta lambda e phi dt / (1 + |phi|^2)      (SPEC 5.8 B0)
//   kRls        weighted recursive least squares, min sum lambda e^2
//   kRlsForget  the same with forgetting factor f = 1 - dt / forget_time
// with e = y - w'phi. A coefficient held fixed is expressed by the caller
// zeroing its regressor entry (and moving its contribution into y).
// Not thread-safe; one per module and model.
#pragma once

#include <limits>
#include <span>

#include <Eigen/Dense>

#include "core/util/params.h"

namespace mmrl::pendulum {

namespace learner_detail {
// WeightedLearner<4>::UpdateOther's covariance RLS step (w, and P
// column-major) in vector lanes (learner.cc), the bits of the scalar code it
// replaces; AVX when the CPU has it, else SSE2: the same bits
// (tests/core/learner_test.cc).
void RlsUpdate4(double* p, double* w, const double* phi, double y, double lambda, double f);
// Test hook: false keeps RlsUpdate4 on SSE2 lanes.
void AllowWideRlsLanes(bool allowed);
}  // namespace learner_detail

enum class LearningRule { kLms = 0, kNlms = 1, kRls = 2, kRlsForget = 3 };

inline constexpr EnumName<LearningRule> kLearningRuleNames[] = {
    {LearningRule::kLms, "LMS"},
    {LearningRule::kNlms, "NLMS"},
    {LearningRule::kRls, "RLS"},
    {LearningRule::kRlsForget, "RLS_FORGET"}};
constexpr std::span<const EnumName<LearningRule>> EnumNames(LearningRule) {
  return kLearningRuleNames;
}

struct LearnerOptions {
  LearningRule rule = LearningRule::kRls;
  double eta = 1.0;           // LMS / NLMS learning rate (1/s)
  double forget_time = 20.0;  // s, kRlsForget: f = 1 - dt / forget_time [A] SPEC 5.2
  double init_cov = 100.0;    // initial RLS covariance scale, P = init_cov I [A] SPEC 5.2
  // kRls / kRlsForget only: keep the information form (below) instead of the
  // covariance P, for a fit whose w is read far less often than it is updated
  // (MLQC's reward model, eq 40: read at each Riccati solve). Not a parameter
  // of the model: the estimate is the same up to rounding.
  bool information_form = false;
};

template <int N>
class WeightedLearner {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;

  WeightedLearner() = default;
  WeightedLearner(const LearnerOptions& o, const Vec& w0) : o_(o), w_(w0) {
    P_ = Mat::Identity() * o.init_cov;
    info_ = IsRls() && o.information_form;
    if (info_) {
      // The prior of RLS's start (w0, P0 = init_cov I) as information: A = P0^-1, b = A w0.
      P_ = Mat::Identity() * (1.0 / o.init_cov);
      b_ = P_ * w0;
    }
  }

  // One sample with weight lambda in [0, 1]; rate_scale multiplies the
  // LMS/NLMS rate (the learning-rate schedule of B1).
  // NLMS (MLQC's dynamics, eq 39, in B0/B1) and the information form (its
  // reward model, eq 40) inline where the regressor is built, so that phi
  // stays in registers; the other rules out of line.
  void Update(const Vec& phi, double y, double lambda, double dt, double rate_scale = 1.0) {
    if (info_) {
      UpdateInformation(phi, y, lambda, dt);
      return;
    }
    if (o_.rule == LearningRule::kNlms) {
      if constexpr (N == 4) {
        // Eigen's w.dot(phi), phi.squaredNorm() and w += g phi for a 4-vector
        // (pairs (0, 2) and (1, 3), then their sum), written out on scalars:
        // the same bits, without loading phi's entries (just stored one by
        // one) as pairs, which stalls.
        const double dot = (w_(0) * phi(0) + w_(2) * phi(2)) + (w_(1) * phi(1) + w_(3) * phi(3));
        const double sq = (phi(0) * phi(0) + phi(2) * phi(2)) + (phi(1) * phi(1) + phi(3) * phi(3));
        const double e = y - dot;
        const double g = o_.eta * rate_scale * lambda * e * dt / (1.0 + sq);
        // w stored by pairs, as MlqcAgent::Observe copies it next (a pair
        // load of two single stores waits for both).
        using V2d = double __attribute__((vector_size(16)));
        using V2dU = double __attribute__((vector_size(16), aligned(8)));
        const V2d w01 = {w_(0) + g * phi(0), w_(1) + g * phi(1)};
        const V2d w23 = {w_(2) + g * phi(2), w_(3) + g * phi(3)};
        *reinterpret_cast<V2dU*>(w_.data()) = w01;
        *reinterpret_cast<V2dU*>(w_.data() + 2) = w23;
      } else {
        const double e = y - w_.dot(phi);
        w_ += (o_.eta * rate_scale * lambda * e * dt / (1.0 + phi.squaredNorm())) * phi;
      }
      return;
    }
    UpdateOther(phi, y, lambda, dt, rate_scale);
  }
  [[gnu::noinline]] void UpdateOther(const Vec& phi, double y, double lambda, double dt,
                                     double rate_scale) {
    if constexpr (N == 4) {
      if (IsRls()) {
        // MLQC's dynamics (eq 39) under B2 and Figure 8: the RLS case below
        // in vector lanes, the same bits (learner_detail::RlsUpdate4).
        const double f = Forget(dt);
        if (f == 1.0 && lambda < 1e-12) return;
        learner_detail::RlsUpdate4(P_.data(), w_.data(), phi.data(), y, lambda, f);
        return;
      }
    }
    const double e = y - w_.dot(phi);
    switch (o_.rule) {
      case LearningRule::kLms:
        w_ += (o_.eta * rate_scale * lambda * e * dt) * phi;
        break;
      case LearningRule::kNlms:
        w_ += (o_.eta * rate_scale * lambda * e * dt / (1.0 + phi.squaredNorm())) * phi;
        break;
      case LearningRule::kRls:
      case LearningRule::kRlsForget: {
        const double f = Forget(dt);
        if (f == 1.0 && lambda < 1e-12) break;
        const Vec pphi = P_ * phi;
        const double denom = f + lambda * phi.dot(pphi);
        const Vec k = (lambda / denom) * pphi;
        w_ += k * e;
        // P <- sym((P - k pphi') / f), sym(A) = (A + A') / 2, one pair of
        // mirrored entries at a time, in registers: each entry is
        // (P(i,j) - k(i) pphi(j)) / f, as the matrix expression computes it
        // entry by entry (x / 1 == x, so f = 1 skips the division), and the
        // pair's mean is written to both.
        const bool divide = f != 1.0;
        for (int j = 0; j < N; ++j) {
          for (int i = 0; i < j; ++i) {
            double a = P_(i, j) - k(i) * pphi(j);
            double b = P_(j, i) - k(j) * pphi(i);
            if (divide) {
              a /= f;
              b /= f;
            }
            P_(i, j) = P_(j, i) = 0.5 * (a + b);
          }
          double d = P_(j, j) - k(j) * pphi(j);
          if (divide) d /= f;
          P_(j, j) = d;
        }
        break;
      }
    }
  }

  // Re-expresses the fit in shifted regressors phi = T phi' (w' = T'w, P' = T'P T).
  // Information form: A = P^-1 -> T^-1 A T^-T, b = A w -> T^-1 b.
  void Transform(const Mat& T) {
    if (info_) {
      const Mat t_inv = T.inverse();
      const Mat a = P_.template selfadjointView<Eigen::Lower>();
      P_ = t_inv * a * t_inv.transpose();
      b_ = t_inv * b_;
      stale_ = true;
      return;
    }
    w_ = T.transpose() * w_;
    P_ = T.transpose() * P_ * T;
  }

  const Vec& w() const {
    if (stale_) Solve();
    return w_;
  }
  // Sets w (test hooks, exact models); in the information form, b = A w.
  void set_w(const Vec& w) {
    if (info_) {
      if (stale_) Solve();  // leaves A as is
      b_ = P_.template selfadjointView<Eigen::Lower>() * w;
    }
    w_ = w;
    stale_ = false;
  }
  // Test hooks, information form: A (its lower triangle; the upper is
  // not read) and b.
  const Mat& information_matrix() const { return P_; }
  const Vec& information_vector() const { return b_; }
  // The covariance P (in the information form, A^-1).
  Mat P() const {
    if (!info_) return P_;
    const Mat a = P_.template selfadjointView<Eigen::Lower>();
    return a.inverse();
  }

 private:
  bool IsRls() const {
    return o_.rule == LearningRule::kRls || o_.rule == LearningRule::kRlsForget;
  }
  // The forgetting factor f = 1 - dt / forget_time (1 without forgetting),
  // divided when dt changes, not at every sample (a caller's dt is its
  // fixed step): the same quotient of the same operands, the same bits.
  double Forget(double dt) {
    if (o_.rule != LearningRule::kRlsForget) return 1.0;
    if (!(dt == forget_dt_)) {  // equal dt: the same f (+-0 too); NaN never equal
      forget_dt_ = dt;
      forget_f_ = 1.0 - dt / o_.forget_time;
    }
    return forget_f_;
  }
  // Weighted RLS in information form (rank-1 update of the normal equations):
  //   A <- f A + lambda phi phi',  b <- f b + lambda y phi,  w = A^-1 b,
  // which is the covariance form's estimate (P = A^-1 by the matrix inversion
  // lemma; the same start w0, P0 and the same skip of lambda < 1e-12 at f = 1)
  // in exact arithmetic. Per sample 28 multiply-adds on A's lower triangle
  // and 7 on b instead of P phi, k and the 49-entry P update; the 7x7 solve
  // (Cholesky, LDL' if A is not numerically positive definite) happens when w
  // is read. Rounding: w agrees with the covariance form to a relative 1e-9
  // over 200 000 samples of MLQC's reward regressors (eq 40;
  // tests/core/learner_test.cc).
  void UpdateInformation(const Vec& phi, double y, double lambda, double dt) {
    const double f = Forget(dt);
    if (f == 1.0 && lambda < 1e-12) return;
    double lp[N];
    for (int i = 0; i < N; ++i) lp[i] = lambda * phi(i);
    // Entry by entry (lower triangle of A, then b):
    //   f != 1:  A(i,j) = f A(i,j) + lp(i) phi(j),  b(i) = f b(i) + y lp(i)
    //   f == 1:  A(i,j) += lp(i) phi(j),            b(i) += y lp(i)
    // Two rows of a column in the two lanes of a vector, each lane the
    // entry's operations (the same bits; tests/core/learner_test.cc): 12
    // pairs and 4 single entries for MLQC's 7 reward regressors (eq 40),
    // instead of 28 scalar entries. One branch on f per sample (a select
    // per entry measured slower than the scalar loops).
    if (f != 1.0) {
      LowerPairs<true>(phi, lp, y, f);
    } else {
      LowerPairs<false>(phi, lp, y, f);
    }
    stale_ = true;
  }
  // Two doubles in the lanes of an SSE2 vector; V2U for unaligned access to
  // a matrix's or vector's entries.
  using V2 = double __attribute__((vector_size(16)));
  using V2U = double __attribute__((vector_size(16), aligned(8), may_alias));
  template <bool kForget>
  __attribute__((always_inline)) void LowerPairs(const Vec& phi, const double* lp, double y,
                                                 double f) {
    const V2 fv = {f, f}, yv = {y, y};
    double* a = P_.data();
    for (int j = 0; j < N; ++j) {
      const double pj = phi(j);
      const V2 pjv = {pj, pj};
      int i = j;
      for (; i + 1 < N; i += 2) {
        V2U* q = reinterpret_cast<V2U*>(a + j * N + i);
        const V2 l = {lp[i], lp[i + 1]};
        if constexpr (kForget) {
          *q = fv * *q + l * pjv;
        } else {
          *q = *q + l * pjv;
        }
      }
      if (i < N) {
        double& q = a[j * N + i];
        if constexpr (kForget) {
          q = f * q + lp[i] * pj;
        } else {
          q = q + lp[i] * pj;
        }
      }
    }
    double* bb = b_.data();
    int i = 0;
    for (; i + 1 < N; i += 2) {
      V2U* q = reinterpret_cast<V2U*>(bb + i);
      const V2 l = {lp[i], lp[i + 1]};
      if constexpr (kForget) {
        *q = fv * *q + yv * l;
      } else {
        *q = *q + yv * l;
      }
    }
    if (i < N) {
      if constexpr (kForget) {
        bb[i] = f * bb[i] + y * lp[i];
      } else {
        bb[i] = bb[i] + y * lp[i];
      }
    }
  }
  void Solve() const {
    Eigen::LLT<Mat, Eigen::Lower> llt(P_);
    if (llt.info() == Eigen::Success) {
      w_ = llt.solve(b_);
    } else {
      const Mat a = P_.template selfadjointView<Eigen::Lower>();
      w_ = a.ldlt().solve(b_);
    }
    stale_ = false;
  }

  LearnerOptions o_;
  mutable Vec w_ = Vec::Zero();
  Mat P_ = Mat::Identity();  // the covariance P, or in the information form A (lower triangle)
  Vec b_ = Vec::Zero();      // information form: b
  bool info_ = false;
  // Forget's last dt and its f (NaN at the start: the first call divides).
  double forget_dt_ = std::numeric_limits<double>::quiet_NaN();
  double forget_f_ = 1.0;
  mutable bool stale_ = false;  // information form: w_ is not A^-1 b
};

}  // namespace mmrl::pendulum
