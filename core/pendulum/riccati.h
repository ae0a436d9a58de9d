// Continuous-time algebraic Riccati equations for the discounted LQ problem
// of MLQC (eq 42; SPEC 5.4, 5.7).
//
// Eq 42, 0 = P/tau - P A - A'P + P B R^-1 B'P - Q, is the standard CARE
//   At'P + P At - P S P + Q = 0,   At = A - I/(2 tau),   S = B R^-1 B'
// (the paper's P is the curvature of V = v0 - (x - xv)'P(x - xv)/2, so its
// sign convention matches the standard one). The *stabilising* solution makes
// At - S P Hurwitz. Q may be indefinite (the bottom module's reward curvature
// is negative), so P may be indefinite or negative definite; it is never
// forced positive. When the Hamiltonian has eigenvalues on the imaginary axis
// there is no stabilising solution and the solvers say so.
//
// Two solvers:
//   SolveCare      the checked reference: the stable invariant subspace of the
//                  Hamiltonian H = [[At, -S], [-Q, -At']] (Eigen EigenSolver),
//                  any size; used by tests and as the fast path's fallback.
//   SolveCare2     the production path for MLQC's 2x2 problems with
//                  A = [[0, 1], [a21, a22]], B = (0, b)': closed form. H's
//                  characteristic polynomial is even, z^2 + E2 z + det H with
//                  z = lambda^2, which gives the two stable closed-loop
//                  eigenvalues; in companion form they fix P uniquely.
//                  Checked against SolveCare in tests; falls back to it when
//                  its own residual check fails.
// All functions are pure and thread-safe.
#pragma once

#include <Eigen/Dense>

namespace mmrl::pendulum {

enum class CareStatus {
  kOk = 0,
  kNoStabilisingSolution,  // Hamiltonian eigenvalue on the imaginary axis (|Re| <= tol ||H||)
  kSingular,               // stable subspace not complementary (X1 singular), or S = 0
  kBadInput,               // NaN/Inf, non-square or mismatched sizes, R not positive
  kInaccurate,             // a solution was found but its residual check failed
};
const char* CareStatusName(CareStatus s);

struct CareOptions {
  double imag_axis_tol = 1e-9;  // |Re lambda| <= tol * ||H||_inf counts as on the axis [SPEC 5.4]
  double residual_tol = 1e-8;   // relative residual ||res|| / (1 + ||Q|| + ||P||...) accepted
};

struct CareSolution {
  CareStatus status = CareStatus::kBadInput;
  Eigen::MatrixXd P;    // stabilising solution (valid iff status == kOk)
  double residual = 0;  // max |entry| of At'P + P At - P S P + Q
};

// Reference solver of At'P + P At - P B R^-1 B'P + Q = 0 (the caller passes
// At, i.e. applies the discount shift itself; see DiscountShift).
CareSolution SolveCare(const Eigen::MatrixXd& At, const Eigen::MatrixXd& B,
                       const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                       const CareOptions& options = {});

// A - I/(2 tau).
Eigen::MatrixXd DiscountShift(const Eigen::MatrixXd& A, double tau);

// The MLQC problem: A = [[0, 1], [a21, a22]], B = (0, b)', symmetric Q, scalar R > 0, tau > 0.
struct Care2Problem {
  double a21 = 0, a22 = 0, b = 1;
  Eigen::Matrix2d Q = Eigen::Matrix2d::Zero();
  double R = 0.1;
  double tau = 1.0;
};

struct Care2Solution {
  CareStatus status = CareStatus::kBadInput;
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  double residual = 0;
  bool used_fallback = false;  // the closed form failed its check; SolveCare answered
};

Care2Solution SolveCare2(const Care2Problem& p, const CareOptions& options = {});

// Residual of the discounted equation 42 for the MLQC problem (max |entry|).
double Care2Residual(const Care2Problem& p, const Eigen::Matrix2d& P);

// Value centre of eq 43: (Q + P A) xv = q - P kbar, with q = Q xr and
// kbar = (0, k). Returns false if Q + P A is (numerically) singular.
bool ValueCentre(const Eigen::Matrix2d& A, const Eigen::Matrix2d& P, const Eigen::Matrix2d& Q,
                 const Eigen::Vector2d& q, const Eigen::Vector2d& kbar, Eigen::Vector2d* xv);

}  // namespace mmrl::pendulum
