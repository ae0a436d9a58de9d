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

#include <span>

#include <Eigen/Dense>

#include "core/util/params.h"

namespace mmrl::pendulum {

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
};

template <int N>
class WeightedLearner {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;

  WeightedLearner() = default;
  WeightedLearner(const LearnerOptions& o, const Vec& w0) : o_(o), w_(w0) {
    P_ = Mat::Identity() * o.init_cov;
  }

  // One sample with weight lambda in [0, 1]; rate_scale multiplies the
  // LMS/NLMS rate (the learning-rate schedule of B1).
  void Update(const Vec& phi, double y, double lambda, double dt, double rate_scale = 1.0) {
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
        const double f = o_.rule == LearningRule::kRlsForget ? 1.0 - dt / o_.forget_time : 1.0;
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
  void Transform(const Mat& T) {
    w_ = T.transpose() * w_;
    P_ = T.transpose() * P_ * T;
  }

  const Vec& w() const { return w_; }
  Vec& mutable_w() { return w_; }
  const Mat& P() const { return P_; }

 private:
  LearnerOptions o_;
  Vec w_ = Vec::Zero();
  Mat P_ = Mat::Identity();
};

}  // namespace mmrl::pendulum
