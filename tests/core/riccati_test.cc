#include "core/pendulum/riccati.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/util/rng.h"

namespace mmrl::pendulum {
namespace {

// Tolerances in one place.
constexpr double kOracleTol = 1e-3;     // SPEC 5.7 values are printed to 4 decimals
constexpr double kResidualTol = 1e-8;   // HJB / CARE residual (SPEC 8)
constexpr double kAgreementTol = 1e-7;  // fast path vs Hamiltonian reference

Care2Problem Top() {
  Care2Problem p;
  p.a21 = 9.8;
  p.a22 = -0.1;
  p.b = 1;
  p.Q << 1, 0, 0, 0;
  p.R = 0.1;
  p.tau = 1;
  return p;
}
Care2Problem Bottom() {
  Care2Problem p = Top();
  p.a21 = -9.8;
  p.Q << -1, 0, 0, 0;
  return p;
}
Eigen::Matrix2d A(const Care2Problem& p) {
  Eigen::Matrix2d a;
  a << 0, 1, p.a21, p.a22;
  return a;
}
Eigen::Vector2d Gain(const Care2Problem& p, const Eigen::Matrix2d& P) {
  return Eigen::Vector2d(p.b * P(1, 0), p.b * P(1, 1)) / p.R;  // K = R^-1 B'P
}
Eigen::Vector2cd ClosedLoop(const Care2Problem& p, const Eigen::Matrix2d& P) {
  const Eigen::Vector2d k = Gain(p, P);
  Eigen::Matrix2d cl = A(p);
  cl(1, 0) -= p.b * k(0);
  cl(1, 1) -= p.b * k(1);
  return cl.eigenvalues();
}
CareSolution Reference(const Care2Problem& p) {
  Eigen::MatrixXd B(2, 1);
  B << 0, p.b;
  Eigen::MatrixXd R(1, 1);
  R << p.R;
  return SolveCare(DiscountShift(A(p), p.tau), B, p.Q, R);
}

TEST(RiccatiTest, TopOracle) {
  const Care2Problem p = Top();
  for (const Eigen::Matrix2d& P :
       {Eigen::Matrix2d(SolveCare2(p).P), Eigen::Matrix2d(Reference(p).P)}) {
    EXPECT_NEAR(P(0, 0), 5.5759, kOracleTol);
    EXPECT_NEAR(P(0, 1), 1.6891, kOracleTol);
    EXPECT_NEAR(P(1, 1), 0.5243, kOracleTol);
    const Eigen::Vector2d k = Gain(p, P);
    EXPECT_NEAR(k(0), 16.8909, kOracleTol);
    EXPECT_NEAR(k(1), 5.2431, kOracleTol);
    Eigen::Vector2cd ev = ClosedLoop(p, P);
    double lo = std::min(ev(0).real(), ev(1).real()), hi = std::max(ev(0).real(), ev(1).real());
    EXPECT_NEAR(lo, -2.8866, kOracleTol);
    EXPECT_NEAR(hi, -2.4565, kOracleTol);
    EXPECT_LT(Care2Residual(p, P), kResidualTol);
  }
  EXPECT_EQ(SolveCare2(p).status, CareStatus::kOk);
  EXPECT_FALSE(SolveCare2(p).used_fallback);
}

TEST(RiccatiTest, BottomOracleIsDestabilising) {
  const Care2Problem p = Bottom();
  const Care2Solution s = SolveCare2(p);
  ASSERT_EQ(s.status, CareStatus::kOk);
  EXPECT_NEAR(s.P(0, 0), -0.6538, kOracleTol);
  EXPECT_NEAR(s.P(0, 1), -0.0178, kOracleTol);
  EXPECT_NEAR(s.P(1, 1), -0.0659, kOracleTol);
  const Eigen::Vector2d k = Gain(p, s.P);
  EXPECT_NEAR(k(0), -0.1783, kOracleTol);
  EXPECT_NEAR(k(1), -0.6591, kOracleTol);
  const Eigen::Vector2cd ev = ClosedLoop(p, s.P);
  EXPECT_NEAR(ev(0).real(), 0.2796, kOracleTol);  // positive feedback pumps energy
  EXPECT_NEAR(std::abs(ev(0).imag()), 3.0893, kOracleTol);
  // Stabilising for the discounted problem: Re < 1/(2 tau).
  EXPECT_LT(ev(0).real(), 0.5);
  EXPECT_LT(s.residual, kResidualTol);
  EXPECT_LT((s.P - Reference(p).P).cwiseAbs().maxCoeff(), kAgreementTol);
}

TEST(RiccatiTest, NoSolutionCaseIsDetected) {
  Care2Problem p = Bottom();
  p.R = 0.05;
  EXPECT_EQ(SolveCare2(p).status, CareStatus::kNoStabilisingSolution);
  EXPECT_EQ(Reference(p).status, CareStatus::kNoStabilisingSolution);
}

TEST(RiccatiTest, BadInputsAreRejected) {
  Care2Problem p = Top();
  p.a21 = std::nan("");
  EXPECT_EQ(SolveCare2(p).status, CareStatus::kBadInput);
  p = Top();
  p.R = 0;
  EXPECT_EQ(SolveCare2(p).status, CareStatus::kBadInput);
  p = Top();
  p.b = 0;
  EXPECT_EQ(SolveCare2(p).status, CareStatus::kSingular);
  EXPECT_EQ(SolveCare(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Zero(2, 1),
                      Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Ones(1, 1))
                .status,
            CareStatus::kBadInput);
}

TEST(RiccatiTest, ValueCentreOracleAndHjbResidual) {
  const Care2Problem p = Top();
  const Eigen::Matrix2d P = SolveCare2(p).P;
  const Eigen::Vector2d xr(0.1, 0), kbar(0, 0.5);
  const Eigen::Vector2d q = p.Q * xr;
  Eigen::Vector2d xv;
  ASSERT_TRUE(ValueCentre(A(p), P, p.Q, q, kbar, &xv));
  EXPECT_NEAR(xv(0), 0.21017, kOracleTol);
  EXPECT_NEAR(xv(1), -0.81999, kOracleTol);
  // HJB of (42)-(45): V/tau = max_u r + V_x f for the quadratic V with v0 from eq 44.
  const double r0 = 0.3;
  const double v0 = p.tau * (r0 - 0.5 * (xv - xr).dot(p.Q * (xv - xr)));
  Rng rng(3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d x(4 * rng.Uniform() - 2, 4 * rng.Uniform() - 2);
    const Eigen::Vector2d e = x - xv;
    const double V = v0 - 0.5 * e.dot(P * e);
    const Eigen::Vector2d Vx = -P * e;
    const double u = -(p.b / p.R) * (P.row(1).dot(e));  // eq 45
    const double r = r0 - 0.5 * (x - xr).dot(p.Q * (x - xr)) - 0.5 * p.R * u * u;
    const Eigen::Vector2d f = A(p) * x + kbar + Eigen::Vector2d(0, p.b * u);
    EXPECT_NEAR(V / p.tau, r + Vx.dot(f), kResidualTol * (1 + std::abs(V)));
  }
}

// Random MLQC-shaped problems: the closed form agrees with the Hamiltonian
// reference, and every solution is symmetric, has a small residual and a
// stable discounted closed loop; a problem one says is unsolvable the other
// does too.
TEST(RiccatiTest, FastPathMatchesReferenceOnRandomProblems) {
  int solved = 0, unsolved = 0;
  for (uint64_t seed = 1; seed <= 2000; ++seed) {
    Rng rng(seed);
    Care2Problem p;
    p.a21 = 30 * rng.Uniform() - 15;
    p.a22 = 2 * rng.Uniform() - 1;
    p.b = 0.05 + 2 * rng.Uniform();
    const double q11 = 4 * rng.Uniform() - 2, q22 = rng.Uniform() - 0.5, q12 = rng.Uniform() - 0.5;
    p.Q << q11, q12, q12, q22;
    p.R = 0.01 + rng.Uniform();
    p.tau = 0.3 + 2 * rng.Uniform();
    const Care2Solution fast = SolveCare2(p);
    const CareSolution ref = Reference(p);
    if (ref.status != CareStatus::kOk) {
      EXPECT_NE(fast.status, CareStatus::kOk) << "seed " << seed;
      ++unsolved;
      continue;
    }
    ASSERT_EQ(fast.status, CareStatus::kOk) << "seed " << seed;
    ++solved;
    const double scale = 1 + ref.P.cwiseAbs().maxCoeff();
    EXPECT_LT((fast.P - ref.P).cwiseAbs().maxCoeff(), kAgreementTol * scale) << "seed " << seed;
    EXPECT_EQ(fast.P(0, 1), fast.P(1, 0));
    EXPECT_LT(fast.residual, kResidualTol * scale * scale) << "seed " << seed;
    const Eigen::Vector2cd ev = ClosedLoop(p, fast.P);
    EXPECT_LT(std::max(ev(0).real(), ev(1).real()), 1 / (2 * p.tau)) << "seed " << seed;
  }
  EXPECT_GT(solved, 500);  // both branches are exercised
  EXPECT_GT(unsolved, 50);
}

// The reference on general random n x n problems (n = 1..4, m = 1..2 inputs).
TEST(RiccatiTest, ReferenceSolvesRandomGeneralProblems) {
  int solved = 0;
  for (uint64_t seed = 1; seed <= 500; ++seed) {
    Rng rng(seed + 10000);
    const int n = 1 + static_cast<int>(rng.UniformInt(4));
    const int m = 1 + static_cast<int>(rng.UniformInt(2));
    Eigen::MatrixXd At(n, n), B(n, m), Q(n, n), R = Eigen::MatrixXd::Identity(m, m);
    for (int i = 0; i < n * n; ++i) At.data()[i] = rng.Normal();
    for (int i = 0; i < n * m; ++i) B.data()[i] = rng.Normal();
    for (int i = 0; i < n * n; ++i) Q.data()[i] = rng.Normal();
    Q = (Q * Q.transpose()).eval() - (seed % 3 == 0 ? 0.5 : 0.0) * Eigen::MatrixXd::Identity(n, n);
    R *= 0.1 + rng.Uniform();
    const CareSolution s = SolveCare(At, B, Q, R);
    if (s.status != CareStatus::kOk) continue;
    ++solved;
    EXPECT_LT((s.P - s.P.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    const double scale = 1 + s.P.cwiseAbs().maxCoeff();
    EXPECT_LT(s.residual, kResidualTol * scale * scale) << "seed " << seed;
    const Eigen::MatrixXd S = B * R.inverse() * B.transpose();
    const Eigen::VectorXcd ev = (At - S * s.P).eigenvalues();
    for (int i = 0; i < n; ++i) EXPECT_LT(ev(i).real(), 0) << "seed " << seed;
  }
  EXPECT_GT(solved, 400);
}

}  // namespace
}  // namespace mmrl::pendulum
