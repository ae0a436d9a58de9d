#include "core/hunting/mmrl_kernels.h"

#include <cstring>

#include "core/hunting/hunting_env.h"

namespace mmrl::hunting {

void DotRowsSse2(const double* f, const double* v, int n, double* ev) {
  using V2d = double __attribute__((vector_size(16)));
  V2d lo[kNumActions], hi[kNumActions];  // (s0, s1), (s2, s3) per row
#pragma GCC unroll 8
  for (int u = 0; u < kNumActions; ++u) lo[u] = hi[u] = V2d{0.0, 0.0};  // (no rep stos)
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    V2d v01, v23;
    std::memcpy(&v01, v + j, sizeof v01);
    std::memcpy(&v23, v + j + 2, sizeof v23);
#pragma GCC unroll 8
    for (int u = 0; u < kNumActions; ++u) {
      V2d a, b;
      std::memcpy(&a, f + u * n + j, sizeof a);
      std::memcpy(&b, f + u * n + j + 2, sizeof b);
      lo[u] += a * v01;
      hi[u] += b * v23;
    }
  }
  for (int u = 0; u < kNumActions; ++u) {
    double s0 = lo[u][0];
    for (int k = j; k < n; ++k) s0 += f[u * n + k] * v[k];
    ev[u] = (s0 + lo[u][1]) + (hi[u][0] + hi[u][1]);
  }
}

__attribute__((target("avx"))) void DotRowsAvx(const double* f, const double* v, int n,
                                               double* ev) {
  using V4d = double __attribute__((vector_size(32)));
  V4d acc[kNumActions];  // (s0, s1, s2, s3) per row
#pragma GCC unroll 8
  for (int u = 0; u < kNumActions; ++u) acc[u] = V4d{0.0, 0.0, 0.0, 0.0};  // (no rep stos)
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    V4d vj;
    std::memcpy(&vj, v + j, sizeof vj);
#pragma GCC unroll 8
    for (int u = 0; u < kNumActions; ++u) {
      V4d a;
      std::memcpy(&a, f + u * n + j, sizeof a);
      acc[u] += a * vj;
    }
  }
  for (int u = 0; u < kNumActions; ++u) {
    double s0 = acc[u][0];
    for (int k = j; k < n; ++k) s0 += f[u * n + k] * v[k];
    ev[u] = (s0 + acc[u][1]) + (acc[u][2] + acc[u][3]);
  }
}

void ShrinkRowSse2(double* f, int n, double k) {
  for (int j = 0; j < n; ++j) f[j] -= k * f[j];  // vectorised by the compiler
}

__attribute__((target("avx"))) void ShrinkRowAvx(double* f, int n, double k) {
  for (int j = 0; j < n; ++j) f[j] -= k * f[j];  // the same, in 4 lanes
}

bool CpuHasAvx() {
  // GCC's check includes the OS's saving of the AVX registers (XCR0).
  static const bool has = __builtin_cpu_supports("avx");
  return has;
}

MmrlKernels BestMmrlKernels() {
  if (CpuHasAvx()) return {&DotRowsAvx, &ShrinkRowAvx};
  return {&DotRowsSse2, &ShrinkRowSse2};
}

}  // namespace mmrl::hunting
