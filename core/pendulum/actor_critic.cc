#include "core/pendulum/actor_critic.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include "core/pendulum/mlqc.h"
#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/fast_math.h"

namespace mmrl::pendulum {

std::string ActorCriticOptions::Validate() const {
  // Each message names the one field it is about.
  if (grid_theta < 2 || grid_theta > 10000) return "grid_theta must be in 2..10000";
  if (grid_omega < 2 || grid_omega > 10000 / grid_theta) {  // grid_theta * grid_omega <= 10000
    return "grid_omega must be at least 2 and grid_theta * grid_omega at most 10000";
  }
  if (window < 1 || (2 * window + 1) * (2 * window + 1) > 64) return "window must be in 1..3";
  if (!(omega_range > 0)) return "omega_range must be positive";
  if (!(tau > 0)) return "tau must be positive";
  if (!(kappa > 0)) return "kappa must be positive";
  if (!(tau_n > 0)) return "tau_n must be positive";
  if (!(eta >= 0)) return "eta must be non-negative";
  if (!(eta_actor >= 0)) return "eta_actor must be non-negative";
  if (!(sigma0 >= 0)) return "sigma0 must be non-negative";
  if (std::isnan(v0)) return "v0 must be a number";
  if (!(v1 > v0)) return "v1 must exceed v0";
  return "";
}

namespace {
// atan x by fdlibm's s_atan.c (Sun Microsystems, 1993: its reduction
// atan x = atan c + atan((x - c) / (1 + c x)) at c = 0.5, 1, 1.5, inf and its
// 11 minimax coefficients, error < 1 ulp), with the two halves of the
// polynomial by Estrin's scheme in w = x^4 instead of Horner's rule. It
// replaces DetAtan (det_math.h) in the actor's squashing function
// s(z) = (2/pi) atan(pi z / 2) (SPEC 7): at most one division and about half
// DetAtan's dependent operations, on the step's critical path. Within 2 ulp of
// DetAtan over 10^6 arguments (tests/core/actor_critic_test.cc; 1 ulp of
// glibc's atan there, DetAtan 2), so the torque moves by at most ~4e-16
// relative.
inline double AtanImpl(double x) {
  static constexpr double kHi[4] = {4.63647609000806093515e-01, 7.85398163397448278999e-01,
                                    9.82793723247329054082e-01, 1.57079632679489655800e+00};
  static constexpr double kLo[4] = {2.26987774529616870924e-17, 3.06161699786838301793e-17,
                                    1.39033110312309984516e-17, 6.12323399573676603587e-17};
  constexpr double a0 = 3.33333333333329318027e-01, a1 = -1.99999999998764832476e-01,
                   a2 = 1.42857142725034663711e-01, a3 = -1.11111104054623557880e-01,
                   a4 = 9.09088713343650656196e-02, a5 = -7.69187620504482999495e-02,
                   a6 = 6.66107313738753120669e-02, a7 = -5.83357013379057348645e-02,
                   a8 = 4.97687799461593236017e-02, a9 = -3.65315727442169155270e-02,
                   a10 = 1.62858201153657823623e-02;
  if (!(x == x)) return x;
  const bool neg = x < 0;
  double t = neg ? -x : x;
  int id;
  if (t < 0.4375) {
    id = -1;
  } else if (t < 0.6875) {
    id = 0;
    t = (2.0 * t - 1.0) / (2.0 + t);
  } else if (t < 1.1875) {
    id = 1;
    t = (t - 1.0) / (t + 1.0);
  } else if (t < 2.4375) {
    id = 2;
    t = (t - 1.5) / (1.0 + 1.5 * t);
  } else if (t < 7.3786976294838206464e19) {  // 2^66
    id = 3;
    t = -1.0 / t;
  } else {
    return neg ? -kHi[3] - kLo[3] : kHi[3] + kLo[3];
  }
  const double z = t * t, w = z * z, w2 = w * w, w4 = w2 * w2;
  const double s1 = z * (((a0 + a2 * w) + (a4 + a6 * w) * w2) + (a8 + a10 * w) * w4);
  const double s2 = w * (((a1 + a3 * w) + (a5 + a7 * w) * w2) + a9 * w4);
  const double r = id < 0 ? t - t * (s1 + s2) : kHi[id] - ((t * (s1 + s2) - kLo[id]) - t);
  return neg ? -r : r;
}
}  // namespace
double ActorAtan(double x) { return AtanImpl(x); }

ActorCriticAgent::ActorCriticAgent(const ActorCriticOptions& options, const TaskInfo& task,
                                   uint64_t seed)
    : o_(options), dt_(task.dt), t_max_(task.t_max), rng_(seed) {
  MMRL_CHECK(o_.Validate().empty(), o_.Validate());
  width_ = 2 * o_.window + 1;
  stride_ = o_.grid_omega + 2 * o_.window;
  // One entry past the last row: the width-7 kernels' fourth lane of
  // columns 4-7 (b = 0 there) may reach it.
  const size_t k = static_cast<size_t>(o_.grid_theta) * stride_ + 1;
  u_.assign(k, 0.0);
  wa_.assign(k, 0.0);
  e_.assign(k, 0.0);
  decay_e_ = 1 - dt_ / o_.kappa;
  inv_st_ = 1 / (2 * kPi / o_.grid_theta);
  inv_sw_ = 1 / (2 * o_.omega_range / (o_.grid_omega - 1));
  inv_v_span_ = 1 / (o_.v1 - o_.v0);
  for (int d = 0; d <= o_.window; ++d) exp_d2_[d] = DetExp(-static_cast<double>(d * d));
  decay_n_ = DetExp(-dt_ / o_.tau_n);
  gain_n_ = std::sqrt(1 - decay_n_ * decay_n_);
  incremental_ = width_ == 7 && o_.grid_theta >= 14;
  discount_ = 1 - dt_ / o_.tau;
  inv_dt_ = 1 / dt_;
}

namespace {
std::atomic<bool> g_avx_allowed{true};
bool UseAvx() {
  static const bool has_avx = __builtin_cpu_supports("avx");
  return has_avx && g_avx_allowed.load(std::memory_order_relaxed);
}
}  // namespace

// Along one axis with centres at c0 + j h: a_d = exp(-(z - d)^2),
// z = (x - c_j0) / h, d = -win..win, up to a factor common to the window
// (which the normalisation cancels): with q = exp(2 z),
//   exp(-(z - d)^2) = exp(-z^2) q^-win  q^(d + win) exp(-d^2),
// so a_(d + win) = q^(d + win) exp(-d^2), k = d + win = 0..2 win: one
// exponential per axis, both axes' in one 2-lane FastExp (core/util/fast_math.h,
// FastExp's bits; |2 z| <= 1.01, inside its range). Computed differently
// from e8af1c4 (which took q and exp(-2 z) and scaled by q^-win): q^6
// carries six times q's error (FastExp's, ~2 ulp) and three roundings of its
// tree, so the basis values b_k (SPEC 7) are within a relative ~3e-15 of the
// exact Gaussians' (before: ~1e-15).
namespace {
template <int W>  // W = 2 win + 1
inline void AxisGaussians(double q, const double* exp_d2, double* a) {
  constexpr int win = W / 2;
  // q^k = q^(k/2) q^(k - k/2): a tree of depth 3 for k <= 6, not a chain of 6.
  double pw[W];
  pw[0] = 1;
  if constexpr (W > 1) pw[1] = q;
  for (int k = 2; k < W; ++k) pw[k] = pw[k / 2] * pw[k - k / 2];
  for (int k = 0; k < W; ++k) a[k] = pw[k] * exp_d2[k < win ? win - k : k - win];
}
// a[0] + ... + a[N - 1] pairwise, (first half) + (second half), the first
// half the longer: depth 3 for N = 7, not a chain of 6.
template <int N>
inline double PairwiseSum(const double* a) {
  if constexpr (N == 1) {
    return a[0];
  } else {
    constexpr int h = (N + 1) / 2;
    return PairwiseSum<h>(a) + PairwiseSum<N - h>(a + h);
  }
}
}  // namespace

void ActorCriticAgent::Features(const PendulumState& x, Basis* out) const {
  switch (width_) {
    case 3:
      return FeaturesW<3>(x, out);
    case 5:
      return FeaturesW<5>(x, out);
    default:
      return FeaturesW<7>(x, out);
  }
}

// The window width W = 2 window + 1 known at compile time: the loops unroll
// and the per-axis values stay in registers until their one store (a pair
// load of entries just stored one by one stalls).
template <int W>
void ActorCriticAgent::FeaturesW(const PendulumState& x, Basis* out) const {
  constexpr int win = W / 2;
  const int gt = o_.grid_theta, gw = o_.grid_omega;
  const double st = 2 * kPi / gt;                   // th spacing, centres at -pi + j st
  const double sw = 2 * o_.omega_range / (gw - 1);  // w spacing, centres at -range + j sw
  const double w = std::clamp(x.omega, -o_.omega_range, o_.omega_range);  // [A]
  // Nearest centres (both arguments are >= 0, so + 0.5 and truncation round);
  // the quotient as a product with 1 / spacing (within 1 ulp of it: another
  // centre only where the state lies within 1 ulp of the midpoint of two,
  // where both are nearest).
  const int it = static_cast<int>((x.theta + kPi) * inv_st_ + 0.5);
  const int iw = static_cast<int>((w + o_.omega_range) * inv_sw_ + 0.5);
  // th periodic: the offsets of the window are d st from the nearest centre
  // (win st < pi, so no second wrap).
  // z = offset / spacing as offset * (1 / spacing): within 1 ulp of the
  // quotient (the basis values of SPEC 7 within a relative 1e-15).
  const double zt = WrapAngle(x.theta - (-kPi + it * st)) * inv_st_;
  const double zw = (w - (-o_.omega_range + iw * sw)) * inv_sw_;
  const internal::V2d z2 = {2 * zt, 2 * zw};
  internal::V2d q;
  internal::FastExpLanes<internal::V2d, internal::V2u>(z2, &q);
  double at[W], aw[W];
  AxisGaussians<W>(q[0], exp_d2_, at);
  AxisGaussians<W>(q[1], exp_d2_, aw);
  // Row of th centre (it + a - win) mod gt, without an integer division.
  int r = it - win;
  while (r < 0) r += gt;
  while (r >= gt) r -= gt;
  out->r0 = r;
  for (int a = 0; a < W; ++a) {
    out->row[a] = r * stride_;
    if (++r == gt) r = 0;
  }
  for (int b = 0; b < W; ++b) {
    const int j = iw + b - win;
    if (j < 0 || j >= gw) aw[b] = 0;  // outside the grid: the zero padding
  }
  // The sums pairwise (e8af1c4 added them in a chain: apart by rounding, a
  // relative ~1e-16).
  const double sum_t = PairwiseSum<W>(at), sum_w = PairwiseSum<W>(aw);
  out->col = iw;  // padded column of j = iw - win
  // The normalisation sum over the window factorises: b = at aw / (sum_t sum_w),
  // all of it carried by aw, so that at (the row weights of the dot products'
  // first stage) is ready before the division (e8af1c4 scaled at by 1 / sum_t
  // and aw by 1 / sum_w: b_k apart by ~2 ulp).
  const double norm = 1 / (sum_t * sum_w);
  for (int a = 0; a < W; ++a) out->at[a] = at[a];
  for (int b = 0; b < W; ++b) out->aw[b] = aw[b] * norm;
}

namespace {
using internal::V2d;
inline V2d Load2(const double* p) {
  V2d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void Store2(double* p, V2d v) { std::memcpy(p, &v, sizeof v); }
// Two entries just stored one by one (the basis values): loaded one by one, as
// a pair load of two narrow stores stalls.
inline V2d Pair(const double* p) { return V2d{p[0], p[1]}; }
}  // namespace

// The 7 x 7 window's dot products (V = sum_k w_k b_k, SPEC 7) summed column
// by column: acc_j = sum_a at_a w_(a, j) in the lanes of three 2-double
// registers and one double, then sum_j aw_j acc_j. The same 49 products as
// row by row (sum_a at_a sum_j w_(a, j) aw_j), added in another order: the
// sums differ by at most 14 roundings of the largest partial sum, a relative
// 3e-15 of sum_k |w_k| b_k.
template <>
double ActorCriticAgent::DotW<7>(const std::vector<double>& w, const Basis& b) const {
  V2d acc0 = {0, 0}, acc1 = {0, 0}, acc2 = {0, 0};
  double acc3 = 0;
  for (int a = 0; a < 7; ++a) {
    const double* r = &w[b.row[a] + b.col];
    const double t = b.at[a];
    acc0 += t * Load2(r);
    acc1 += t * Load2(r + 2);
    acc2 += t * Load2(r + 4);
    acc3 += t * r[6];
  }
  const V2d s = acc0 * Pair(b.aw) + acc1 * Pair(b.aw + 2) + acc2 * Pair(b.aw + 4);
  return (s[0] + s[1]) + acc3 * b.aw[6];
}

// The hot window kernels (width 7) in lanes 0-3, 4-5 and 6 of the window's
// columns, built twice: with AVX (where the CPU has it), lanes 0-3 are one
// 4-double operation; without, two 2-double (SSE2) ones. Lane by lane the
// operations are the same IEEE additions and multiplications (no FMA:
// -ffp-contract=off), so both builds give the same bits on every CPU
// (tests/core/actor_critic_test.cc runs both).
namespace {

using internal::V4d;
inline void Load4(const double* p, V4d* v) { std::memcpy(v, p, sizeof *v); }
inline void Store4(double* p, const V4d& v) { std::memcpy(p, &v, sizeof v); }

// sum_k (u_k + c e_k) b_k and, with `wa`, sum_k wa_k b_k: acc_j = sum_a
// at_a w_(a, j) per column, then ((p0 + p2) + p4) + ((p1 + p3) + p5) + p6,
// p_j = acc_j aw_j.
template <bool kActor>
[[gnu::always_inline]] inline void WindowDots7Impl(const int* row, int col, const double* at,
                                                   const double* aw, const double* u,
                                                   const double* e, double c, const double* wa,
                                                   double* v, double* actor) {
  V4d acc_lo = {0, 0, 0, 0}, act_lo = {0, 0, 0, 0};
  V2d acc_mid = {0, 0}, act_mid = {0, 0};
  double acc6 = 0, act6 = 0;
  for (int a = 0; a < 7; ++a) {
    const int off = row[a] + col;
    const double t = at[a];
    V4d u4, e4;
    Load4(u + off, &u4);
    Load4(e + off, &e4);
    acc_lo += t * (u4 + c * e4);
    acc_mid += t * (Load2(u + off + 4) + c * Load2(e + off + 4));
    acc6 += t * (u[off + 6] + c * e[off + 6]);
    if constexpr (kActor) {
      V4d w4;
      Load4(wa + off, &w4);
      act_lo += t * w4;
      act_mid += t * Load2(wa + off + 4);
      act6 += t * wa[off + 6];
    }
  }
  const V4d aw4 = {aw[0], aw[1], aw[2], aw[3]};
  const V2d aw_mid = Pair(aw + 4);
  const V4d p = acc_lo * aw4;
  const V2d s = (V2d{p[0], p[1]} + V2d{p[2], p[3]}) + acc_mid * aw_mid;
  *v = (s[0] + s[1]) + acc6 * aw[6];
  if constexpr (kActor) {
    const V4d pa = act_lo * aw4;
    const V2d sa = (V2d{pa[0], pa[1]} + V2d{pa[2], pa[3]}) + act_mid * aw_mid;
    *actor = (sa[0] + sa[1]) + act6 * aw[6];
  }
}

// p_j = acc_j aw_j summed ((p0 + p2) + p4) + ((p1 + p3) + p5) + p6, as
// WindowDots7Impl.
inline double SumLanes7(const V4d& lo, const V2d& mid, double x6, const V4d& aw4, const V2d& aw_mid,
                        double aw6) {
  const V4d p = lo * aw4;
  const V2d s = (V2d{p[0], p[1]} + V2d{p[2], p[3]}) + mid * aw_mid;
  return (s[0] + s[1]) + x6 * aw6;
}
// The three sums U = sum_k u_k b_k, E = sum_k e_k b_k, A = sum_k wa_k b_k of
// one pass over the window: acc_j = sum_a at_a x_(a, j) per column, columns
// 0-3 and 4-7 in 4-lane registers (lane 7 not summed), then SumLanes7.
[[gnu::always_inline]] inline void WindowSums7Impl(const int* row, int col, const double* at,
                                                   const double* aw, const double* u,
                                                   const double* e, const double* wa, double* out) {
  // Rows 0-3 and 4-6 in two sets of accumulators, added at the end: chains
  // of 4 and 3 additions instead of WindowDots7Impl's 7 (apart from one chain
  // by rounding, a relative ~1e-16 of sum_k |x_k| b_k).
  V4d u0 = {}, e0 = {}, w0 = {}, uh0 = {}, eh0 = {}, wh0 = {};  // rows 0-3
  V4d u1 = {}, e1 = {}, w1 = {}, uh1 = {}, eh1 = {}, wh1 = {};  // rows 4-6
  auto row_into = [&](int a, V4d& cu, V4d& ce, V4d& cw, V4d& cuh, V4d& ceh, V4d& cwh)
      __attribute__((always_inline)) {
    const int off = row[a] + col;
    const double t = at[a];
    V4d x4;
    Load4(u + off, &x4);
    cu += t * x4;
    Load4(e + off, &x4);
    ce += t * x4;
    Load4(wa + off, &x4);
    cw += t * x4;
    Load4(u + off + 4, &x4);
    cuh += t * x4;
    Load4(e + off + 4, &x4);
    ceh += t * x4;
    Load4(wa + off + 4, &x4);
    cwh += t * x4;
  };
  for (int a = 0; a < 4; ++a) row_into(a, u0, e0, w0, uh0, eh0, wh0);
  for (int a = 4; a < 7; ++a) row_into(a, u1, e1, w1, uh1, eh1, wh1);
  const V4d acc[2][3] = {{u0 + u1, e0 + e1, w0 + w1}, {uh0 + uh1, eh0 + eh1, wh0 + wh1}};
  const V4d aw4 = {aw[0], aw[1], aw[2], aw[3]};
  const V2d aw_mid = Pair(aw + 4);
  for (int i = 0; i < 3; ++i) {
    const V4d& lo = acc[0][i];
    const V4d& hi = acc[1][i];
    out[i] = SumLanes7(lo, V2d{hi[0], hi[1]}, hi[2], aw4, aw_mid, aw[6]);
  }
}

// Columns 4-7 in one 4-lane operation, b = 0 in lane 7: that cell (the
// next padded column, or the arrays' extra last entry) gets + 0 (+-0: x + 0
// is x for every x != 0), so the window's 49 cells get the same bits as
// with 2 + 1 lanes, in 42 loads and stores instead of 63.
[[gnu::always_inline]] inline void UpdateWindow7Impl(const int* row, int col, const double* at,
                                                     const double* aw, double add, double shift,
                                                     double ga, double* e, double* u, double* wa) {
  const V4d aw4 = {aw[0], aw[1], aw[2], aw[3]};
  const V4d aw_hi = {aw[4], aw[5], aw[6], 0};
  for (int a = 0; a < 7; ++a) {
    const int off = row[a] + col;
    double* er = e + off;
    double* ur = u + off;
    double* ar = wa + off;
    const double ea = add * at[a], aa = ga * at[a];
    const V4d de4 = ea * aw4;
    const V4d de_hi = ea * aw_hi;
    V4d x;
    Load4(er, &x);
    Store4(er, x + de4);
    Load4(ur, &x);
    Store4(ur, x + shift * de4);
    Load4(ar, &x);
    Store4(ar, x + aa * aw4);
    Load4(er + 4, &x);
    Store4(er + 4, x + de_hi);
    Load4(ur + 4, &x);
    Store4(ur + 4, x + shift * de_hi);
    Load4(ar + 4, &x);
    Store4(ar + 4, x + aa * aw_hi);
  }
}

// The AVX builds: the Impl functions inlined into a caller compiled for AVX
// (always: out of line they are built without AVX and pass 4-lane vectors
// through memory, 1.5x slower in all).
#define MMRL_WINDOW_KERNELS(ATTR, SUFFIX)                                                          \
  ATTR void WindowCritic7##SUFFIX(const int* row, int col, const double* at, const double* aw,     \
                                  const double* u, const double* e, double c, double* v) {         \
    WindowDots7Impl<false>(row, col, at, aw, u, e, c, nullptr, v, nullptr);                        \
  }                                                                                                \
  ATTR void WindowCriticActor7##SUFFIX(const int* row, int col, const double* at,                  \
                                       const double* aw, const double* u, const double* e,         \
                                       double c, const double* wa, double* v, double* actor) {     \
    WindowDots7Impl<true>(row, col, at, aw, u, e, c, wa, v, actor);                                \
  }                                                                                                \
  ATTR void WindowSums7##SUFFIX(const int* row, int col, const double* at, const double* aw,       \
                                const double* u, const double* e, const double* wa, double* out) { \
    WindowSums7Impl(row, col, at, aw, u, e, wa, out);                                              \
  }                                                                                                \
  ATTR void UpdateWindow7##SUFFIX(const int* row, int col, const double* at, const double* aw,     \
                                  double add, double shift, double ga, double* e, double* u,       \
                                  double* wa) {                                                    \
    UpdateWindow7Impl(row, col, at, aw, add, shift, ga, e, u, wa);                                 \
  }
MMRL_WINDOW_KERNELS([[gnu::target("avx")]], Avx)
MMRL_WINDOW_KERNELS(, Sse2)
#undef MMRL_WINDOW_KERNELS

}  // namespace

template <>
double ActorCriticAgent::CriticDotW<7>(const Basis& b) const {
  double v;
  if (UseAvx()) {
    WindowCritic7Avx(b.row, b.col, b.at, b.aw, u_.data(), e_.data(), c_, &v);
  } else {
    WindowCritic7Sse2(b.row, b.col, b.at, b.aw, u_.data(), e_.data(), c_, &v);
  }
  return v;
}

// CriticDotW<7> and DotW<7>(wa_, .) in one pass over the window.
void ActorCriticAgent::CriticAndActorDot7(const Basis& b, double* v, double* actor) const {
  if (UseAvx()) {
    WindowCriticActor7Avx(b.row, b.col, b.at, b.aw, u_.data(), e_.data(), c_, wa_.data(), v, actor);
  } else {
    WindowCriticActor7Sse2(b.row, b.col, b.at, b.aw, u_.data(), e_.data(), c_, wa_.data(), v,
                           actor);
  }
}

template <>
void ActorCriticAgent::UpdateW<7>(double add, double shift, double ga) {
  const Basis& b = *cur_;
  if (UseAvx()) {
    UpdateWindow7Avx(b.row, b.col, b.at, b.aw, add, shift, ga, e_.data(), u_.data(), wa_.data());
  } else {
    UpdateWindow7Sse2(b.row, b.col, b.at, b.aw, add, shift, ga, e_.data(), u_.data(), wa_.data());
  }
}

// O = sum_k b_k(x) b_k(x') over the cells in both windows. b is separable,
// so O = O_th O_w: th rows r0 + a (mod grid_theta) of x meet rows r0' + a'
// of x' where a = a' + dr (dr = r0' - r0 mod grid_theta, and with
// grid_theta >= 14 only one of the two wraps can meet); padded columns
// col + j meet col' + j' where j = j' + (col' - col).
double ActorCriticAgent::Overlap7(const Basis& x, const Basis& next) const {
  const int gt = o_.grid_theta;
  int dr = next.r0 - x.r0;
  if (dr < 0) dr += gt;
  double ot = 0;
  if (dr < 7) {
    for (int a = 0; a + dr < 7; ++a) ot += x.at[a + dr] * next.at[a];
  } else if (gt - dr < 7) {
    const int m = gt - dr;
    for (int a = 0; a + m < 7; ++a) ot += x.at[a] * next.at[a + m];
  }
  const int dc = next.col - x.col;
  double ow = 0;
  if (dc >= 0) {
    for (int j = 0; j + dc < 7; ++j) ow += x.aw[j + dc] * next.aw[j];
  } else {
    for (int j = 0; j - dc < 7; ++j) ow += x.aw[j] * next.aw[j - dc];
  }
  return ot * ow;
}

template <int W>
double ActorCriticAgent::DotW(const std::vector<double>& w, const Basis& b) const {
  const int width = W > 0 ? W : width_;
  double s = 0;
  for (int a = 0; a < width; ++a) {
    const double* r = &w[b.row[a] + b.col];
    double inner = 0;
    for (int j = 0; j < width; ++j) inner += r[j] * b.aw[j];
    s += b.at[a] * inner;
  }
  return s;
}

template <int W>
double ActorCriticAgent::CriticDotW(const Basis& b) const {
  const int width = W > 0 ? W : width_;
  double s = 0;
  for (int a = 0; a < width; ++a) {
    const double* u = &u_[b.row[a] + b.col];
    const double* e = &e_[b.row[a] + b.col];
    double inner = 0;
    for (int j = 0; j < width; ++j) inner += (u[j] + c_ * e[j]) * b.aw[j];
    s += b.at[a] * inner;
  }
  return s;
}

// The trace's change at the window of x (cur_) and the actor's update there.
template <int W>
void ActorCriticAgent::UpdateW(double add, double shift, double ga) {
  const int width = W > 0 ? W : width_;
  const Basis& b = *cur_;
  for (int a = 0; a < width; ++a) {
    double* er = &e_[b.row[a] + b.col];
    double* ur = &u_[b.row[a] + b.col];
    double* ar = &wa_[b.row[a] + b.col];
    const double ea = add * b.at[a], aa = ga * b.at[a];
    for (int j = 0; j < width; ++j) {
      const double de = ea * b.aw[j];
      er[j] += de;
      ur[j] += shift * de;  // w = u + C e_hat unchanged by the trace's change
      ar[j] += aa * b.aw[j];
    }
  }
}

double ActorCriticAgent::Dot(const std::vector<double>& w, const Basis& b) const {
  return width_ == 7 ? DotW<7>(w, b) : DotW<0>(w, b);
}

double ActorCriticAgent::CriticDot(const Basis& b) const {
  return width_ == 7 ? CriticDotW<7>(b) : CriticDotW<0>(b);
}

void ActorCriticAgent::AllowWideLanes(bool allowed) { g_avx_allowed.store(allowed); }

void ActorCriticAgent::FlushAll() {
  for (size_t k = 0; k < u_.size(); ++k) {
    u_[k] += c_ * e_[k];
    e_[k] *= s_;
  }
  s_ = 1;
  c_ = 0;
}

// Marsaglia's polar method as Rng::Normal, keeping the pair's second variate
// (half the logarithms); the noise is the agent's own stream, which nothing
// else draws from, so the normals are drawn kNormalBatch at a time ahead of
// their use: the same values in the same order, drawn in a loop whose
// iterations overlap instead of one logarithm on every other step's chain.
double ActorCriticAgent::NextNormal() {
  if (normal_next_ == kNormalBatch) {
    for (int i = 0; i < kNormalBatch; i += 2) {
      for (;;) {
        const double u = 2.0 * rng_.Uniform() - 1.0;
        const double v = 2.0 * rng_.Uniform() - 1.0;
        const double s = u * u + v * v;
        if (s > 0 && s < 1) {
          const double f = std::sqrt(-2.0 * DetLog(s) / s);
          normals_[i] = u * f;
          normals_[i + 1] = v * f;
          break;
        }
      }
    }
    normal_next_ = 0;
  }
  return normals_[normal_next_++];
}

double ActorCriticAgent::Value(const PendulumState& x) const {
  Basis b;
  Features(x, &b);
  return CriticDot(b);
}

double ActorCriticAgent::ActorOutput(const PendulumState& x) const {
  Basis b;
  Features(x, &b);
  return Dot(wa_, b);
}

void ActorCriticAgent::BeginTrial(int /*trial*/) {
  FlushAll();
  std::fill(e_.begin(), e_.end(), 0.0);
  next_valid_ = false;
  noise_ = NextNormal();  // [A] a stationary draw at every trial start
  sigma_sum_ = 0;
  steps_ = 0;
}

double ActorCriticAgent::Act(const PendulumState& x) {
  double actor = 0;
  const bool same = next_valid_ && x.theta == next_x_.theta && x.omega == next_x_.omega;
  if (same) {
    std::swap(cur_, next_);
  } else {
    Features(x, cur_);
  }
  next_valid_ = false;
  if (same && incremental_) {  // Observe's V and A after its update
    v_cur_ = next_v_;
    actor = next_a_;
  } else if (width_ == 7) {
    CriticAndActorDot7(*cur_, &v_cur_, &actor);
  } else {
    v_cur_ = CriticDot(*cur_);
    actor = Dot(wa_, *cur_);
  }
  // (V1 - V) / (V1 - V0) as (V1 - V) * (1 / (V1 - V0)): within 1 ulp.
  sigma_ = o_.sigma0 * std::clamp((o_.v1 - v_cur_) * inv_v_span_, 0.0, 1.0);
  sigma_sum_ += sigma_;
  ++steps_;
  const double z = actor + sigma_ * noise_;
  return t_max_ * (2 / kPi) * AtanImpl(kPi * z / 2);
}

void ActorCriticAgent::Observe(const PendulumState& /*x*/, double /*torque*/, double /*thdd*/,
                               double reward, const PendulumState& next) {
  // cur_ and v_cur_ hold the features and V of x (from Act; w unchanged since).
  Features(next, next_);
  next_x_ = next;
  next_valid_ = true;
  // V(x') = sum_k (u_k + C e_hat_k) b_k(x') (SPEC 7). Incremental: as
  // U + C E, the two sums apart (the same products, reassociated: apart by
  // rounding, a relative ~1e-15 of sum_k |w_k| b_k); A(x') from the same pass.
  double sums[3] = {0, 0, 0};  // U, E, A at x'
  double overlap = 0;
  double v_next;
  if (incremental_) {
    const Basis& b = *next_;
    if (UseAvx()) {
      WindowSums7Avx(b.row, b.col, b.at, b.aw, u_.data(), e_.data(), wa_.data(), sums);
    } else {
      WindowSums7Sse2(b.row, b.col, b.at, b.aw, u_.data(), e_.data(), wa_.data(), sums);
    }
    overlap = Overlap7(*cur_, b);
    v_next = sums[0] + c_ * sums[1];
  } else {
    v_next = CriticDot(*next_);
  }
  // (... ) / dt as (...) * (1 / dt): within 1 ulp.
  const double delta = reward + (discount_ * v_next - v_cur_) * inv_dt_;
  // de/dt = -e/kappa + b(x), Euler: e <- (1 - dt/kappa) e + dt b(x) (e = s e_hat).
  s_ *= decay_e_;
  const double add = dt_ / s_, shift = -c_;
  // dwA/dt = eta_A delta n b(x).
  // The factors without delta multiplied first (off the chain that waits on
  // delta; e8af1c4 multiplied left to right: apart by ~1 ulp).
  const double ga = (o_.eta_actor * noise_ * dt_) * delta;
  if (width_ == 7) {
    UpdateW<7>(add, shift, ga);
  } else {
    UpdateW<0>(add, shift, ga);
  }
  // dw/dt = eta delta e for every k: w += g s e_hat, i.e. C += g s.
  c_ += (o_.eta * dt_ * s_) * delta;  // in that order as ga above
  if (incremental_) {
    // The update moved u by shift add b(x), e_hat by add b(x) and wA by
    // ga b(x) on x's window, so at x' (O = sum_k b_k(x) b_k(x')):
    //   U += shift add O, E += add O, A += ga O, and V = U + C E with the new C.
    // The same V(x'), A(x') as a pass over the updated weights, up to
    // rounding (a relative ~1e-15; recomputed from the weights every step,
    // so nothing accumulates). The flush below leaves w = u + C e_hat as is.
    const double ao = add * overlap;
    next_v_ = (sums[0] + shift * ao) + c_ * (sums[1] + ao);
    next_a_ = sums[2] + ga * overlap;
  }
  if (s_ < kRenormScale) FlushAll();
  noise_ = decay_n_ * noise_ + gain_n_ * NextNormal();
}

void ActorCriticAgent::EndTrial(double /*upright_time*/) {}

void ActorCriticAgent::TrialScalars(std::vector<NamedValue>* out) const {
  out->push_back({"sigma", steps_ > 0 ? sigma_sum_ / steps_ : 0.0});
}

std::vector<SnapshotKind> ActorCriticAgent::snapshot_kinds() const {
  const int cells = o_.grid_theta * o_.grid_omega;
  return {{"critic", cells, "critic weights w_k by centre i_th + grid_theta i_w"},
          {"actor", cells, "actor weights wA_k by centre i_th + grid_theta i_w"}};
}

void ActorCriticAgent::Snapshot(int trial, std::vector<ModuleSnapshot>* out) const {
  // Index i_th + grid_theta i_w, without the padding.
  const int gt = o_.grid_theta, gw = o_.grid_omega;
  std::vector<double> w(static_cast<size_t>(gt) * gw), wa(w.size());
  for (int i = 0; i < gt; ++i) {
    for (int j = 0; j < gw; ++j) {
      const int k = Index(i, j);
      w[i + gt * j] = u_[k] + c_ * e_[k];
      wa[i + gt * j] = wa_[k];
    }
  }
  out->push_back({trial, 0, "critic", std::move(w)});
  out->push_back({trial, 0, "actor", std::move(wa)});
}

}  // namespace mmrl::pendulum
