#include "core/pendulum/riccati.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

namespace mmrl::pendulum {
namespace {

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

double MaxAbs(const Eigen::MatrixXd& m) { return m.size() ? m.cwiseAbs().maxCoeff() : 0.0; }

// max |At'P + P At - P S P + Q|.
double Residual(const Eigen::MatrixXd& At, const Eigen::MatrixXd& S, const Eigen::MatrixXd& Q,
                const Eigen::MatrixXd& P) {
  return MaxAbs(At.transpose() * P + P * At - P * S * P + Q);
}

// Relative acceptance scale of a residual.
double Scale(const Eigen::MatrixXd& At, const Eigen::MatrixXd& S, const Eigen::MatrixXd& Q,
             const Eigen::MatrixXd& P) {
  const double p = MaxAbs(P);
  return 1.0 + MaxAbs(Q) + 2 * MaxAbs(At) * p + MaxAbs(S) * p * p;
}

}  // namespace

const char* CareStatusName(CareStatus s) {
  switch (s) {
    case CareStatus::kOk:
      return "ok";
    case CareStatus::kNoStabilisingSolution:
      return "no stabilising solution";
    case CareStatus::kSingular:
      return "singular";
    case CareStatus::kBadInput:
      return "bad input";
    case CareStatus::kInaccurate:
      return "inaccurate";
  }
  return "?";
}

Eigen::MatrixXd DiscountShift(const Eigen::MatrixXd& A, double tau) {
  return A - Eigen::MatrixXd::Identity(A.rows(), A.cols()) / (2 * tau);
}

CareSolution SolveCare(const Eigen::MatrixXd& At, const Eigen::MatrixXd& B,
                       const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                       const CareOptions& options) {
  CareSolution out;
  const Eigen::Index n = At.rows();
  if (n == 0 || At.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n ||
      R.rows() != B.cols() || R.cols() != B.cols() || !AllFinite(At) || !AllFinite(B) ||
      !AllFinite(Q) || !AllFinite(R)) {
    return out;
  }
  Eigen::LLT<Eigen::MatrixXd> r_llt(0.5 * (R + R.transpose()));
  if (r_llt.info() != Eigen::Success) return out;  // R must be positive definite
  const Eigen::MatrixXd S = B * r_llt.solve(B.transpose());
  const Eigen::MatrixXd Qs = 0.5 * (Q + Q.transpose());
  Eigen::MatrixXd H(2 * n, 2 * n);
  H << At, -S, -Qs, -At.transpose();
  const double h_norm = H.cwiseAbs().rowwise().sum().maxCoeff();
  Eigen::EigenSolver<Eigen::MatrixXd> es(H, /*computeEigenvectors=*/true);
  if (es.info() != Eigen::Success) {
    out.status = CareStatus::kInaccurate;
    return out;
  }
  const Eigen::VectorXcd ev = es.eigenvalues();
  std::vector<Eigen::Index> stable;
  for (Eigen::Index i = 0; i < 2 * n; ++i) {
    if (std::abs(ev[i].real()) <= options.imag_axis_tol * std::max(1.0, h_norm)) {
      out.status = CareStatus::kNoStabilisingSolution;
      return out;
    }
    if (ev[i].real() < 0) stable.push_back(i);
  }
  if (static_cast<Eigen::Index>(stable.size()) != n) {
    out.status = CareStatus::kNoStabilisingSolution;
    return out;
  }
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::MatrixXcd X(2 * n, n);
  for (Eigen::Index j = 0; j < n; ++j) X.col(j) = V.col(stable[j]);
  const Eigen::MatrixXcd X1 = X.topRows(n), X2 = X.bottomRows(n);
  Eigen::FullPivLU<Eigen::MatrixXcd> lu(X1);
  lu.setThreshold(1e-10);
  if (!lu.isInvertible()) {
    out.status = CareStatus::kSingular;
    return out;
  }
  // P X1 = X2  =>  P = X2 X1^-1, i.e. P' = X1'^-1 X2'.
  const Eigen::MatrixXcd Pc = X1.transpose().fullPivLu().solve(X2.transpose()).transpose();
  Eigen::MatrixXd P = Pc.real();
  P = 0.5 * (P + P.transpose()).eval();
  out.P = P;
  out.residual = Residual(At, S, Qs, P);
  if (!P.allFinite() || out.residual > options.residual_tol * Scale(At, S, Qs, P)) {
    out.status = CareStatus::kInaccurate;
    return out;
  }
  // Closed-loop stability of At - S P.
  const Eigen::VectorXcd cl = (At - S * P).eigenvalues();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(cl[i].real() < 0)) {
      out.status = CareStatus::kInaccurate;
      return out;
    }
  }
  out.status = CareStatus::kOk;
  return out;
}

double Care2Residual(const Care2Problem& p, const Eigen::Matrix2d& P) {
  const double h = 1.0 / (2 * p.tau);
  Eigen::Matrix2d At;
  At << -h, 1, p.a21, p.a22 - h;
  Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
  S(1, 1) = p.b * p.b / p.R;
  return (At.transpose() * P + P * At - P * S * P + p.Q).cwiseAbs().maxCoeff();
}

Care2Solution SolveCare2(const Care2Problem& p, const CareOptions& options) {
  Care2Solution out;
  if (!std::isfinite(p.a21) || !std::isfinite(p.a22) || !std::isfinite(p.b) || !p.Q.allFinite() ||
      !(p.R > 0) || !std::isfinite(p.R) || !(p.tau > 0) || !std::isfinite(p.tau)) {
    return out;
  }
  const double s = p.b * p.b / p.R;
  if (!(s > 0) || !std::isfinite(s)) {
    out.status = CareStatus::kSingular;  // no control authority
    return out;
  }
  const double h = 1.0 / (2 * p.tau);
  const double q11 = p.Q(0, 0), q12 = 0.5 * (p.Q(0, 1) + p.Q(1, 0)), q22 = p.Q(1, 1);
  const double a21 = p.a21, a22h = p.a22 - h;
  Eigen::Matrix4d H;
  H << -h, 1, 0, 0,         //
      a21, a22h, 0, -s,     //
      -q11, -q12, h, -a21,  //
      -q12, -q22, -1, -a22h;
  // det(lambda I - H) = lambda^4 + E2 lambda^2 + det H (H is Hamiltonian).
  double e2 = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) e2 += H(i, i) * H(j, j) - H(i, j) * H(j, i);
  }
  const double e4 = H.determinant();
  const double h_norm = H.cwiseAbs().rowwise().sum().maxCoeff();
  const double tol = options.imag_axis_tol * std::max(1.0, h_norm);
  const double disc = e2 * e2 - 4 * e4;
  double tr = 0, d = 0;  // sum and product of the two stable eigenvalues
  if (disc >= 0) {
    const double sq = std::sqrt(disc);
    // Numerically stable roots of z^2 + e2 z + e4.
    const double qq = -0.5 * (e2 + (e2 >= 0 ? sq : -sq));
    const double z1 = qq;
    const double z2 = qq != 0 ? e4 / qq : 0.0;
    if (!(z1 > 0) || !(z2 > 0)) {
      out.status = CareStatus::kNoStabilisingSolution;  // lambda = +-sqrt(z) imaginary or 0
      return out;
    }
    const double m1 = -std::sqrt(z1), m2 = -std::sqrt(z2);
    if (-m1 <= tol || -m2 <= tol) {
      out.status = CareStatus::kNoStabilisingSolution;
      return out;
    }
    tr = m1 + m2;
    d = m1 * m2;
  } else {
    const std::complex<double> z(-0.5 * e2, 0.5 * std::sqrt(-disc));
    const std::complex<double> mu = -std::sqrt(z);  // principal sqrt has Re >= 0
    if (-mu.real() <= tol) {
      out.status = CareStatus::kNoStabilisingSolution;
      return out;
    }
    tr = 2 * mu.real();
    d = std::norm(mu);
  }
  // Closed loop At - S P = [[-h, 1], [a21 - s p12, a22h - s p22]] in companion form.
  const double p22 = (a22h - h - tr) / s;
  const double p12 = (d + a21 + h * (a22h - s * p22)) / s;
  const double p11 = -(p.a22 - 2 * h) * p12 - a21 * p22 + s * p12 * p22 - q12;
  out.P << p11, p12, p12, p22;
  out.residual = Care2Residual(p, out.P);
  const double scale = 1.0 + std::abs(q11) + std::abs(q12) + std::abs(q22) +
                       2 * h_norm * out.P.cwiseAbs().maxCoeff() +
                       s * out.P.cwiseAbs().maxCoeff() * out.P.cwiseAbs().maxCoeff();
  if (out.P.allFinite() && out.residual <= options.residual_tol * scale) {
    out.status = CareStatus::kOk;
    return out;
  }
  // The closed form lost accuracy (e.g. nearly repeated roots): ask the reference.
  Eigen::Matrix2d At;
  At << -h, 1, a21, a22h;
  Eigen::Matrix<double, 2, 1> B(0, p.b);
  Eigen::Matrix<double, 1, 1> R;
  R << p.R;
  const CareSolution ref = SolveCare(At, B, p.Q, R, options);
  out.used_fallback = true;
  out.status = ref.status;
  out.residual = ref.residual;
  out.P = ref.status == CareStatus::kOk ? Eigen::Matrix2d(ref.P) : Eigen::Matrix2d::Zero();
  return out;
}

bool ValueCentre(const Eigen::Matrix2d& A, const Eigen::Matrix2d& P, const Eigen::Matrix2d& Q,
                 const Eigen::Vector2d& q, const Eigen::Vector2d& kbar, Eigen::Vector2d* xv) {
  const Eigen::Matrix2d M = Q + P * A;
  const double det = M.determinant();
  const double scale = M.cwiseAbs().maxCoeff();
  if (!std::isfinite(det) || std::abs(det) <= 1e-12 * std::max(1e-300, scale * scale)) {
    return false;
  }
  const Eigen::Vector2d rhs = q - P * kbar;
  *xv = Eigen::Vector2d(M(1, 1) * rhs(0) - M(0, 1) * rhs(1), M(0, 0) * rhs(1) - M(1, 0) * rhs(0)) /
        det;
  return xv->allFinite();
}

}  // namespace mmrl::pendulum
