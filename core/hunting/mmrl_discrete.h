// Discrete multiple model-based RL (Sections 2 and 3.1; SPEC 2.3).
//
// Module i holds a dynamic model F_i(s'|s,u), a reward model r_i(s,u) and a
// value function V_i(s). Per step, with lambda(t) the current responsibility:
//   q(s,u) = sum_i lambda_i [ r_i(s,u) + gamma sum_s' F_i(s'|s,u) V_i(s') ]   (32)
//   u ~ P(u|s) proportional to exp(beta q(s,u))                                (33)
// After observing s' and r, the responsibility is the posterior under the
// temporal-continuity prior (eqs 11, 21-22):
//   lambda_i <- lambda_i^alpha max(F_i(s'|s,u), epsilon) / sum_j (...),
// the prior lambda_i^alpha made from log lambda_i, kept in log space shifted to
// a maximum of 0 (MmrlAgent::Update);
// and every model learns from its responsibility-weighted error (Section 3.1):
//   F_i(j|s,u) += eta_f lambda_i (c(j,s') - F_i(j|s,u))   (rows stay normalised)
//   r_i(s,u)   += eta_r lambda_i (r - r_i(s,u))
//   V_i(s)     += eta_v lambda_i delta,  delta = r + gamma V(s') - V(s),        (20)
//   with V(.) = sum_j lambda_j V_j(.) (eq 37) and V(terminal) = 0 (eq 18).
// The updates use the posterior lambda(t) that includes the current
// transition: "lambda_i(t) weights the transition t-1 -> t" (SPEC 2.3.5).
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <string>
#include <tuple>
#include <vector>

#include "core/hunting/agent.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_kernels.h"
#include "core/util/params.h"
#include "core/util/rng.h"

namespace mmrl::hunting {

inline constexpr int kFigure3State = CellIndex(2, 1);  // "current prey position (2,1)"
inline constexpr int kStay = 4;
// A row of F is folded back to scale 1 before its scale falls below this
// (MmrlAgent::Update).
inline constexpr double kMinRowScale = 0x1p-64;
// [A] SPEC 3: Figure 3b's prediction map.
inline constexpr SnapshotKind kPredictionSnapshot = {
    "prediction", kCells, "F_i(s'| s = (2,1), u = stay) by next cell s' (Figure 3b)"};

struct MmrlOptions {
  int modules = 4;           // n [P]
  double gamma = 0.9;        // discount factor [P, appendix]
  double beta = 1.0;         // Gibbs inverse temperature, eq 33 [P]
  double alpha = 0.8;        // temporal prior exponent, eq 22 [P]
  double eta_f = 0.2;        // dynamic-model learning rate [A] (sweep {0.05, 0.1, 0.2, 0.5})
  double eta_r = 0.2;        // reward-model learning rate [A]
  double eta_v = 0.2;        // value learning rate, eq 20 [A]
  double epsilon = 1e-12;    // floor of F_i(s'|s,u) in the likelihood, eq 21 [A]
  double init_floor = 1e-3;  // F_i(.|s,u) = normalise(U(0,1) + init_floor) [A]; random F is
                             // essential: identical F_i never differentiate (SPEC 2.3.7)

  std::string Validate() const;
  // The parameters by configuration name (core/util/params.h).
  static constexpr auto Params() {
    using O = MmrlOptions;
    return std::tuple{Param("modules", &O::modules),
                      Param("gamma", &O::gamma),
                      Param("beta", &O::beta),
                      Param("alpha", &O::alpha),
                      Param("eta_f", &O::eta_f),
                      Param("eta_r", &O::eta_r),
                      Param("eta_v", &O::eta_v),
                      Param("epsilon", &O::epsilon),
                      Param("init_floor", &O::init_floor)};
  }
};

class MmrlAgent final : public HuntingAgent {
 public:
  using Options = MmrlOptions;
  static constexpr int kMaxModules = 16;

  MmrlAgent(const MmrlOptions& options, int num_states, uint64_t seed);

  // [A] lambda_i = 1/n at the start of every trial (the prey kind is redrawn).
  void BeginTrial() override;
  int Act(int state) override;
  void Update(const Transition& t) override;

  int num_modules() const override { return options_.modules; }
  std::span<const double> responsibilities() const override {
    return {lambda_, static_cast<size_t>(options_.modules)};
  }
  std::span<const double> likelihoods() const override {
    return {likelihood_, static_cast<size_t>(options_.modules)};
  }
  double ModuleValue(int module, int state) const override { return V(module, state); }
  // Per module "value" (V_i) and "prediction".
  std::vector<SnapshotKind> snapshot_kinds() const override {
    return {kValueSnapshot, kPredictionSnapshot};
  }
  void Snapshot(const HuntingDynamics& task, int trial,
                std::vector<ModuleSnapshot>* out) const override;

  // Read access to the learned models (Figure 3, tests).
  double F(int module, int state, int action, int next) const {
    return scale_[RowIndex(module, state, action)] * f_[Row(module, state, action) + next];
  }
  double r(int module, int state, int action) const {
    return r_[(static_cast<size_t>(module) * num_states_ + state) * kNumActions + action];
  }
  double V(int module, int state) const {
    return v_[static_cast<size_t>(module) * stride_ + state];
  }
  // q(s,u) of eq 32 under the current responsibilities.
  void ActionValues(int state, double* q) const;

 private:
  // Update and ActionValues for kN modules, or options_.modules if kN is 0:
  // the same operations, with the loops over modules of a known length for
  // the default 4.
  template <int kN>
  void UpdateN(const Transition& t);
  template <int kN>
  void ActionValuesN(int state, double* q) const;

  // F_i(.|s,u) is stored state-major, [state][module][action][next], so that
  // the rows one step reads (every module's, at one state) are one block.
  size_t RowIndex(int module, int state, int action) const {
    return (static_cast<size_t>(state) * options_.modules + module) * kNumActions + action;
  }
  size_t Row(int module, int state, int action) const {
    return RowIndex(module, state, action) * stride_;
  }

  // 32-byte aligned storage for the rows of F and the V_i (AVX loads).
  template <class T>
  struct AlignedAllocator {
    using value_type = T;
    AlignedAllocator() = default;
    template <class U>
    AlignedAllocator(const AlignedAllocator<U>&) {}  // NOLINT: an allocator converts implicitly
    T* allocate(size_t count) {
      return static_cast<T*>(::operator new (count * sizeof(T), std::align_val_t{32}));
    }
    void deallocate(T* p, size_t) { ::operator delete (p, std::align_val_t{32}); }
    bool operator==(const AlignedAllocator&) const { return true; }
  };
  using AlignedVector = std::vector<double, AlignedAllocator<double>>;

  MmrlOptions options_;
  int num_states_;
  // The length in memory of a row of F and of a V_i: num_states_, or 49 + 3
  // zeros for the hunting task's 49 states, so that every row starts on 32
  // bytes. The zeros leave every sum of mmrl_kernels.h as it is: entry 48
  // goes to the same partial sum s_0 after the same terms, and s_1 .. s_3
  // add 0 * 0 (a padding of 50 states would move entry 49 to s_1: not done).
  int stride_;
  Rng rng_;
  // The loops over next states (core/hunting/mmrl_kernels.h).
  MmrlKernels kernels_;
  // ActionValues by ActionValuesAvx (the CPU has AVX, rows padded to 52).
  bool use_action_values_avx_;
  // F_i(j|s,u) = scale_[RowIndex(i,s,u)] f_[Row(i,s,u) + j]: each row is a
  // scale times a vector, so that the update of eq 21's model (Section 3.1),
  // F <- (1 - k) F + k c(., s'), scales one number and adds to one entry
  // instead of scaling 49 (Update() says what that changes).
  AlignedVector f_;            // [state][module][action][next] (Row)
  std::vector<double> scale_;  // [state][module][action] (RowIndex), 1 at the start
  std::vector<double> r_;      // [module][state][action]
  AlignedVector v_;            // [module][state], stride_ apart
  // log lambda_i up to a constant shared by the modules, shifted so that its
  // maximum is 0 (eq 11 normalises, so the constant cancels).
  double log_lambda_[kMaxModules];
  // lambda_i^alpha up to a shared factor, exp(alpha log_lambda_i) (the
  // largest is 1): the temporal prior of eq 22 for the next transition,
  // computed at the end of Update() (1 in BeginTrial()).
  double prior_[kMaxModules];
  double lambda_[kMaxModules];
  double likelihood_[kMaxModules];  // F_i(s'|s,u) before the update, eq 21
};
static_assert(HuntingAgentType<MmrlAgent>);

}  // namespace mmrl::hunting
