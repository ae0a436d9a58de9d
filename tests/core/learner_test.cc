#include "core/pendulum/learner.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "core/util/rng.h"

namespace mmrl::pendulum {
namespace {

using Vec7 = Eigen::Matrix<double, 7, 1>;

// MLQC's reward regressors (eq 40) along a wandering state, responsibility
// weights that are often near 0 or 1, and a noisy quadratic target.
struct Stream {
  Rng rng{31};
  double t = 0.3, w = 0;
  Vec7 truth = (Vec7() << -1, 0.2, 0.1, 0.5, -0.05, -0.02, 0).finished();
  void Next(Vec7* psi, double* y, double* lambda) {
    t = std::clamp(t + 0.01 * w, -3.0, 3.0);
    w = std::clamp(w + 0.3 * (2 * rng.Uniform() - 1) - 0.01 * t, -8.0, 8.0);
    *psi << 1, t, w, t * t, t * w, w * w, 0;
    const double u = rng.Uniform();
    *lambda = u < 0.3 ? 1e-14 * u : (u < 0.6 ? 1 - 1e-9 * u : u);
    *y = truth.dot(*psi) + 0.01 * (2 * rng.Uniform() - 1);
  }
};

double RelDiff(const Vec7& a, const Vec7& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

// The bound learner.h states: the information form's w is the covariance
// form's to a relative 1e-9 over 200 000 samples, with and without forgetting,
// through re-centrings (Transform) and a set_w.
void ExpectFormsAgree(LearningRule rule) {
  LearnerOptions cov{rule, 1.0, 20.0, 100.0, false};
  LearnerOptions info = cov;
  info.information_form = true;
  Vec7 w0 = Vec7::Zero();
  w0(6) = -0.05;
  WeightedLearner<7> a(cov, w0), b(info, w0);
  Stream s;
  double worst = 0, residual = 0;
  for (int k = 1; k <= 200000; ++k) {
    Vec7 psi;
    double y, lambda;
    s.Next(&psi, &y, &lambda);
    if (k == 1999) residual = RelDiff(a.w(), s.truth);  // before the first re-centring
    a.Update(psi, y, lambda, 0.01);
    b.Update(psi, y, lambda, 0.01);
    if (k % 2000 == 0) {
      // A re-centring by d as MlqcAgent::Recentre builds it.
      const double d = 0.3 * (2 * s.rng.Uniform() - 1);
      Eigen::Matrix<double, 7, 7> tr = Eigen::Matrix<double, 7, 7>::Identity();
      tr(1, 0) = d;
      tr(3, 0) = d * d;
      tr(3, 1) = 2 * d;
      tr(4, 2) = d;
      a.Transform(tr);
      b.Transform(tr);
      s.t -= d;
    }
    if (k % 500 == 0) worst = std::max(worst, RelDiff(b.w(), a.w()));
    if (k == 100000) {
      Vec7 w = a.w();
      w(0) += 0.5;
      a.set_w(w);
      b.set_w(w);
    }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(residual, 0.1);  // the fits find the target (the test is not vacuous)
  EXPECT_LT((b.P() - a.P()).cwiseAbs().maxCoeff(), 1e-6 * a.P().cwiseAbs().maxCoeff());
}

TEST(LearnerTest, InformationFormEqualsRls) { ExpectFormsAgree(LearningRule::kRls); }
TEST(LearnerTest, InformationFormEqualsRlsWithForgetting) {
  ExpectFormsAgree(LearningRule::kRlsForget);
}

TEST(LearnerTest, InformationFormIsIgnoredByTheGradientRules) {
  for (const LearningRule rule : {LearningRule::kLms, LearningRule::kNlms}) {
    LearnerOptions plain{rule, 1.0, 20.0, 100.0, false};
    LearnerOptions flagged = plain;
    flagged.information_form = true;
    WeightedLearner<7> a(plain, Vec7::Zero()), b(flagged, Vec7::Zero());
    Stream s;
    for (int k = 0; k < 1000; ++k) {
      Vec7 psi;
      double y, lambda;
      s.Next(&psi, &y, &lambda);
      a.Update(psi, y, lambda, 0.01);
      b.Update(psi, y, lambda, 0.01);
    }
    EXPECT_EQ(a.w(), b.w());
    EXPECT_NE(a.w(), Vec7::Zero());
  }
}

// The covariance form's update for N = 4 as it was written before the vector
// lanes (learner_detail::CovarianceDowndate4): the scalar loop over mirrored pairs.
struct ScalarRls4 {
  using Vec4 = Eigen::Vector4d;
  Vec4 w;
  Eigen::Matrix4d P = Eigen::Matrix4d::Identity() * 100.0;
  double forget_time;
  void Update(const Vec4& phi, double y, double lambda, double dt) {
    const double e = y - w.dot(phi);
    const double f = forget_time > 0 ? 1.0 - dt / forget_time : 1.0;
    if (f == 1.0 && lambda < 1e-12) return;
    const Vec4 pphi = P * phi;
    const double denom = f + lambda * phi.dot(pphi);
    const Vec4 k = (lambda / denom) * pphi;
    w += k * e;
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < j; ++i) {
        double a = P(i, j) - k(i) * pphi(j);
        double b = P(j, i) - k(j) * pphi(i);
        if (f != 1.0) {
          a /= f;
          b /= f;
        }
        P(i, j) = P(j, i) = 0.5 * (a + b);
      }
      double d = P(j, j) - k(j) * pphi(j);
      if (f != 1.0) d /= f;
      P(j, j) = d;
    }
  }
  void Transform(const Eigen::Matrix4d& T) {
    w = T.transpose() * w;
    P = T.transpose() * P * T;
  }
};

bool SameBits(const double* a, const double* b, int n) {
  return std::memcmp(a, b, sizeof(double) * static_cast<size_t>(n)) == 0;
}

// MLQC's dynamics regressors (eq 39: t, w, T / Tmax, 1) along a wandering
// state, through re-centrings as MlqcAgent::Recentre builds them: the vector
// lanes (AVX and SSE2) give the scalar loop's w and P bit for bit.
void ExpectLanesAreTheLoop(bool avx, double forget_time) {
  learner_detail::AllowWideRlsLanes(avx);
  const LearningRule rule = forget_time > 0 ? LearningRule::kRlsForget : LearningRule::kRls;
  const Eigen::Vector4d w0(3.0, 0.0, 0.2, 0.0);
  WeightedLearner<4> lanes(LearnerOptions{rule, 1.0, forget_time, 100.0, false}, w0);
  ScalarRls4 loop{w0, Eigen::Matrix4d::Identity() * 100.0, forget_time};
  Rng rng(7);
  double t = 0.3, w = 0, centre = 0;  // the local angle is t - centre
  int differ = 0;
  for (int k = 1; k <= 100000; ++k) {
    t = std::clamp(t + 0.01 * w, -3.0, 3.0);
    w = std::clamp(w + 0.3 * (2 * rng.Uniform() - 1) - 0.01 * t, -8.0, 8.0);
    const double torque = 5 * (2 * rng.Uniform() - 1);
    const Eigen::Vector4d phi(t - centre, w, 0.2 * torque, 1.0);
    const double y = -9.8 * t - 0.1 * w + torque + 0.01 * (2 * rng.Uniform() - 1);
    const double u = rng.Uniform();
    const double lambda = u < 0.3 ? 1e-14 * u : (u < 0.6 ? 1 - 1e-9 * u : u);
    lanes.Update(phi, y, lambda, 0.01);
    loop.Update(phi, y, lambda, 0.01);
    if (k % 2000 == 0) {
      Eigen::Matrix4d td = Eigen::Matrix4d::Identity();
      td(0, 3) = 0.3 * (2 * rng.Uniform() - 1);
      centre += td(0, 3);
      lanes.Transform(td);
      loop.Transform(td);
    }
    const Eigen::Matrix4d p = lanes.P();
    if (!SameBits(lanes.w().data(), loop.w.data(), 4) || !SameBits(p.data(), loop.P.data(), 16)) {
      ++differ;
    }
  }
  learner_detail::AllowWideRlsLanes(true);
  EXPECT_EQ(differ, 0);
  EXPECT_LT(std::abs(lanes.w()(0) + 9.8), 0.5);  // the fit finds the slope (not vacuous)
}

TEST(LearnerTest, CovarianceRlsOfFourInLanesIsTheScalarLoop) {
  for (const bool avx : {true, false}) {
    ExpectLanesAreTheLoop(avx, 10.0);  // Figure 8's forgetting
    ExpectLanesAreTheLoop(avx, 20.0);  // B2's
    ExpectLanesAreTheLoop(avx, 0.0);   // no forgetting: no division
  }
}

// The information form's update as it was written before the pairs of
// lanes (WeightedLearner::UpdateInformation), entry by entry, with the same
// start and the same re-expression (Transform).
struct ScalarInformation7 {
  Eigen::Matrix<double, 7, 7> A;
  Vec7 b;
  double forget_time;
  ScalarInformation7(const Vec7& w0, double init_cov, double forget)
      : A(Eigen::Matrix<double, 7, 7>::Identity() * (1.0 / init_cov)), forget_time(forget) {
    b = A * w0;
  }
  void Update(const Vec7& phi, double y, double lambda, double dt) {
    const double f = forget_time > 0 ? 1.0 - dt / forget_time : 1.0;
    if (f == 1.0 && lambda < 1e-12) return;
    double lp[7];
    for (int i = 0; i < 7; ++i) lp[i] = lambda * phi(i);
    if (f != 1.0) {
      for (int j = 0; j < 7; ++j) {
        for (int i = j; i < 7; ++i) A(i, j) = f * A(i, j) + lp[i] * phi(j);
      }
      for (int i = 0; i < 7; ++i) b(i) = f * b(i) + y * lp[i];
    } else {
      for (int j = 0; j < 7; ++j) {
        for (int i = j; i < 7; ++i) A(i, j) += lp[i] * phi(j);
      }
      for (int i = 0; i < 7; ++i) b(i) += y * lp[i];
    }
  }
  void Transform(const Eigen::Matrix<double, 7, 7>& T) {
    const Eigen::Matrix<double, 7, 7> t_inv = T.inverse();
    const Eigen::Matrix<double, 7, 7> a = A.selfadjointView<Eigen::Lower>();
    A = t_inv * a * t_inv.transpose();
    b = t_inv * b;
  }
};

// MLQC's reward regressors (eq 40: 1, t, w, t^2, t w, w^2, T^2) along a
// wandering state, through re-centrings as MlqcAgent::Recentre builds them:
// the pairs of lanes give the scalar loops' A and b bit for bit, with and
// without forgetting (and its skip of lambda < 1e-12).
void ExpectInformationPairsAreTheLoop(double forget_time) {
  const LearningRule rule = forget_time > 0 ? LearningRule::kRlsForget : LearningRule::kRls;
  Vec7 w0 = Vec7::Zero();
  w0(6) = -0.025;
  WeightedLearner<7> pairs(LearnerOptions{rule, 1.0, forget_time, 100.0, true}, w0);
  ScalarInformation7 loop(w0, 100.0, forget_time);
  Rng rng(11);
  double th = 0.3, w = 0, centre = 0;
  int differ = 0;
  for (int k = 1; k <= 100000; ++k) {
    th = std::clamp(th + 0.01 * w, -3.0, 3.0);
    w = std::clamp(w + 0.3 * (2 * rng.Uniform() - 1) - 0.01 * th, -8.0, 8.0);
    const double torque = 5 * (2 * rng.Uniform() - 1);
    const double t = th - centre;
    Vec7 psi;
    psi << 1, t, w, t * t, t * w, w * w, torque * torque;
    const double y =
        -1 + 0.5 * th * th + 0.1 * w - 0.025 * torque * torque + 0.01 * (2 * rng.Uniform() - 1);
    const double u = rng.Uniform();
    const double lambda = u < 0.3 ? 1e-14 * u : (u < 0.6 ? 1 - 1e-9 * u : u);
    pairs.Update(psi, y, lambda, 0.01);
    loop.Update(psi, y, lambda, 0.01);
    if (k % 2000 == 0) {
      const double d = 0.3 * (2 * rng.Uniform() - 1);
      Eigen::Matrix<double, 7, 7> tr = Eigen::Matrix<double, 7, 7>::Identity();
      tr(1, 0) = d;
      tr(3, 0) = d * d;
      tr(3, 1) = 2 * d;
      tr(4, 2) = d;
      centre += d;
      pairs.Transform(tr);
      loop.Transform(tr);
    }
    if (!SameBits(pairs.information_matrix().data(), loop.A.data(), 49) ||
        !SameBits(pairs.information_vector().data(), loop.b.data(), 7)) {
      ++differ;
    }
  }
  EXPECT_EQ(differ, 0);
  // The fit finds the curvature 0.5 of y in the local angle (not vacuous).
  EXPECT_NEAR(pairs.w()(3), 0.5, 0.05);
}

TEST(LearnerTest, InformationFormInPairsOfLanesIsTheScalarLoop) {
  ExpectInformationPairsAreTheLoop(0.0);   // MLQC's reward model (B0-B2): no forgetting
  ExpectInformationPairsAreTheLoop(20.0);  // the paper reading's forgetting
}

}  // namespace
}  // namespace mmrl::pendulum
