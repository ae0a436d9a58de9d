// The two loops over next states of discrete MMRL's step, each with a
// portable SSE2 implementation and an AVX one that gives the same bits (the
// same IEEE operations, lane by lane; no FMA), and the pick of the faster for
// the CPU at hand.
//
// DotRows: the expected next values of eq 32 up to each row's scale,
//   ev[u] = sum_s' G_i(s'|s,u) V_i(s')   for u = 0 .. kNumActions - 1,
// over one state's kNumActions rows G_i (contiguous, n values each), where
// MmrlAgent keeps F_i(.|s,u) = scale(s,u) G_i(.|s,u) and multiplies by the
// scale (core/hunting/mmrl_discrete.h).
//
// Each sum is four partial sums in a fixed order: s_m adds the terms
// j = m mod 4 (j < 4 floor(n / 4)) in increasing j, the last n mod 4 terms
// go to s_0, and ev = (s0 + s1) + (s2 + s3). That order is part of the
// determinism promise (a run's numbers depend on it); both implementations
// below evaluate exactly these IEEE operations, lane by lane, so they give the
// same bits.
//
// DotModules: DotRows for m modules at once, whose rows lie one module
// after the other (f + i kNumActions n) with their values v + i n:
//   ev[i kNumActions + u] = DotRows(f + i kNumActions n, v + i n, n)[u];
// one call per step instead of m. Where n is a multiple of 4 (MmrlAgent's
// padded 52), the AVX one takes two modules at a time (ten add chains side by
// side, not five) and reduces four rows' lanes at once: the same operations.
#pragma once

#include <cstddef>

namespace mmrl::hunting {

using DotRowsFn = void (*)(const double* f, const double* v, int n, double* ev);
using DotModulesFn = void (*)(const double* f, const double* v, int n, int m, double* ev);

// (s0, s1) and (s2, s3) in the two lanes of two SSE2 registers; the rows
// interleaved, so that v is loaded once for all of them and their add chains
// run side by side. Runs on every x86-64 CPU.
void DotRowsSse2(const double* f, const double* v, int n, double* ev);
// (s0, s1, s2, s3) in the four lanes of one AVX register: half the
// instructions. Only on a CPU with AVX (CpuHasAvx()); no FMA is used.
void DotRowsAvx(const double* f, const double* v, int n, double* ev);
void DotModulesSse2(const double* f, const double* v, int n, int m, double* ev);
void DotModulesAvx(const double* f, const double* v, int n, int m, double* ev);  // AVX only

// Four exps in the lanes of one register: out[j] = FastExp(x[j])
// (core/util/fast_math.h FastExp4's bits) and out[j] = DetExp(x[j])
// (core/util/det_math.h DetExpN's bits), each lane evaluated by the same IEEE
// operations as those headers' lanes (no FMA), so the same bits; an argument
// off their fast range takes their own fallback. The AVX ones only on a CPU
// with AVX: half the instructions of SSE2's two registers. `out` may be `x`.
using Exp4Fn = void (*)(const double* x, double* out);
void FastExp4Sse2(const double* x, double* out);
void FastExp4Avx(const double* x, double* out);
void DetExp4Sse2(const double* x, double* out);
void DetExp4Avx(const double* x, double* out);

// MmrlAgent's q(s,u) of eq 32 for m modules (m even) of rows padded to 52
// (n = 49 states): DotModules' sums, then for each module i in order
//   q[u] += lambda[i] (r[i r_stride + u] + gamma (scale[i kNumActions + u] ev_iu)),
// q from 0, in registers (no ev stored): MmrlAgent::ActionValues' operations,
// the same bits. AVX only.
void ActionValuesAvx(const double* f, const double* v, int m, const double* scale, const double* r,
                     size_t r_stride, const double* lambda, double gamma, double* q);

// ActionValuesAvx's q, then FastGibbsWeights(q, kNumActions, beta, w) (eq 33)
// in the same registers: w and the returned sum are its bits. AVX only.
double GibbsWeightsAvx(const double* f, const double* v, int m, const double* scale,
                       const double* r, size_t r_stride, const double* lambda, double gamma,
                       double beta, double* w);

// Whether this CPU (and its OS) runs AVX code.
bool CpuHasAvx();

struct MmrlKernels {
  DotRowsFn dot_rows;
  DotModulesFn dot_modules;
  Exp4Fn fast_exp4;
  Exp4Fn det_exp4;
};
// The AVX kernels where the CPU has AVX, else the SSE2 ones.
MmrlKernels BestMmrlKernels();

}  // namespace mmrl::hunting
