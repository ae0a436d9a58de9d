// The "model" snapshot of one MLQC module (Figures 5, 6 and 8c-e): the one
// owner of its layout. MlqcAgent::Snapshot writes it through the offsets
// below; whoever reads it (the figure checks of dashboard/ and tests/) reads
// it through MlqcModelView instead of indexing the values by hand.
#pragma once

#include <span>
#include <string>

#include "core/run.h"
#include "core/util/check.h"

namespace mmrl::pendulum {

// Offsets into ModuleSnapshot::values of a "model" snapshot (kModelSnapshot).
namespace mlqc_model {
enum Offset : int {
  kThetaC = 0,        // linearisation angle theta_c (SPEC 5.1), rad
  kA21 = 1,           // dynamics thdd_i = a21 xt + a22 w + b T + k (eq 39), physical units
  kA22 = 2,           //
  kB = 3,             //
  kK = 4,             //
  kWr = 5,            // 7 reward weights w_r on psi = (1, t, w, t^2, t w, w^2, T^2) (eq 40)
  kCentreTheta = 12,  // spatial centre c_i (eq 29): theta, omega
  kCentreOmega = 13,  //
  kM00 = 14,          // spatial shape M_i (eq 30): (0,0), (0,1), (1,1)
  kM01 = 15,          //
  kM11 = 16,          //
  kCtrlValid = 17,    // 1 if a valid Riccati solution is in use, else 0
  kP00 = 18,          // P_i of the discounted Riccati equation (eq 42): (0,0), (0,1), (1,1)
  kP01 = 19,          //
  kP11 = 20,          //
  kXvTheta = 21,      // value centre xv_i (eq 43): theta, omega
  kXvOmega = 22,      //
  kLength = 23,
};
inline constexpr int kRewardWeights = 7;
}  // namespace mlqc_model

inline constexpr SnapshotKind kModelSnapshot = {
    "model", mlqc_model::kLength,
    "theta_c, a21, a22, b, k, w_r[0..6] (psi = 1, t, w, t^2, t w, w^2, T^2), c_theta, c_omega, "
    "M00, M01, M11, ctrl_valid, P00, P01, P11, xv_theta, xv_omega (Figures 5, 6, 8c-e)"};

// Named read access to the values of one "model" snapshot (not owned).
class MlqcModelView {
 public:
  explicit MlqcModelView(std::span<const double> values) : v_(values) {
    MMRL_CHECK(values.size() == static_cast<size_t>(mlqc_model::kLength),
               "a model snapshot has " + std::to_string(mlqc_model::kLength) + " values, not " +
                   std::to_string(values.size()));
  }
  // Whether `s` is a well-formed "model" snapshot.
  static bool Is(const ModuleSnapshot& s) {
    return s.kind == kModelSnapshot.kind && s.values.size() == mlqc_model::kLength;
  }

  double operator[](mlqc_model::Offset k) const { return v_[k]; }
  double theta_c() const { return v_[mlqc_model::kThetaC]; }
  double a21() const { return v_[mlqc_model::kA21]; }
  double a22() const { return v_[mlqc_model::kA22]; }
  double b() const { return v_[mlqc_model::kB]; }
  double k() const { return v_[mlqc_model::kK]; }
  double w_r(int j) const {  // j = 0..6, the psi order above
    MMRL_CHECK(j >= 0 && j < mlqc_model::kRewardWeights, "w_r index " + std::to_string(j));
    return v_[mlqc_model::kWr + j];
  }
  double centre_theta() const { return v_[mlqc_model::kCentreTheta]; }
  double centre_omega() const { return v_[mlqc_model::kCentreOmega]; }
  double m00() const { return v_[mlqc_model::kM00]; }
  double m01() const { return v_[mlqc_model::kM01]; }
  double m11() const { return v_[mlqc_model::kM11]; }
  bool ctrl_valid() const { return v_[mlqc_model::kCtrlValid] > 0.5; }
  double p00() const { return v_[mlqc_model::kP00]; }
  double p01() const { return v_[mlqc_model::kP01]; }
  double p11() const { return v_[mlqc_model::kP11]; }
  double xv_theta() const { return v_[mlqc_model::kXvTheta]; }
  double xv_omega() const { return v_[mlqc_model::kXvOmega]; }

 private:
  std::span<const double> v_;
};

}  // namespace mmrl::pendulum
