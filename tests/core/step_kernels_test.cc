// The fast paths of the hunting agents' steps give the same bits as the plain
// code they replace (the determinism promise: a run's numbers must not depend
// on the CPU or on which path ran): DetExpN and DetLogN against DetExp and
// DetLog (core/util/det_math.h), the SSE2 and AVX kernels of discrete MMRL
// against the plain loops (core/hunting/mmrl_kernels.h), and flat Q's stored
// Gibbs weights against SampleGibbs over its Q row (core/hunting/flat_q.h).
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_kernels.h"
#include "core/util/det_math.h"
#include "core/util/fast_math.h"
#include "core/util/gibbs.h"
#include "core/util/rng.h"

namespace mmrl {
namespace {

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

// Arguments that exercise every path: the fast range, its edges, just beyond
// them, DetExp's overflow and underflow, infinities and NaN.
std::vector<double> ExpArguments() {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> x = {0.0,    -0.0,     706.0, -706.0, std::nextafter(706.0, 800.0),
                           -706.5, 709.7,    709.8, -745.0, -746.0,
                           1e-300, -1e-300,  inf,   -inf,   std::nan(""),
                           -1e6,   0.3465736};
  Rng rng(5);
  for (int i = 0; i < 20000; ++i) {
    const double scale = i % 3 == 0 ? 1.0 : (i % 3 == 1 ? 40.0 : 720.0);
    x.push_back((2 * rng.Uniform() - 1) * scale);
  }
  return x;
}

TEST(DetExpNTest, EqualsDetExpBitForBitForEveryCountAndArgument) {
  const std::vector<double> x = ExpArguments();
  for (int n = 1; n <= 16; ++n) {
    for (size_t start = 0; start + n <= x.size(); start += n) {
      double out[16];
      DetExpN(&x[start], out, n);
      for (int i = 0; i < n; ++i) {
        const double want = DetExp(x[start + i]);
        if (std::isnan(want)) {
          ASSERT_TRUE(std::isnan(out[i])) << "x = " << x[start + i];
        } else {
          ASSERT_EQ(Bits(out[i]), Bits(want)) << "n = " << n << ", x = " << x[start + i];
        }
      }
    }
  }
}

TEST(DetExpNTest, WorksInPlace) {
  double x[5] = {-1.5, 0.25, -700.0, 3.0, -0.0};
  double want[5];
  for (int i = 0; i < 5; ++i) want[i] = DetExp(x[i]);
  DetExpN(x, x, 5);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(Bits(x[i]), Bits(want[i]));
}

TEST(DetLogNTest, EqualsDetLogBitForBitForEveryCountAndArgument) {
  const double inf = std::numeric_limits<double>::infinity();
  const double dmin = std::numeric_limits<double>::min();
  std::vector<double> x = {1.0,
                           0.5,
                           2.0,
                           0.70710678118654752440,
                           std::nextafter(0.70710678118654752440, 0.0),
                           dmin,
                           std::nextafter(dmin, 0.0),  // subnormal: DetLog's own path
                           5e-324,
                           std::numeric_limits<double>::max(),
                           1e-12,
                           0.0,
                           -1.0,
                           inf,
                           std::nan("")};
  Rng rng(6);
  for (int i = 0; i < 20000; ++i) {
    x.push_back(i % 2 ? rng.Uniform() : std::exp((2 * rng.Uniform() - 1) * 700));
  }
  for (int n = 1; n <= 16; ++n) {
    for (size_t start = 0; start + n <= x.size(); start += n) {
      double out[16];
      DetLogN(&x[start], out, n);
      for (int i = 0; i < n; ++i) {
        const double want = DetLog(x[start + i]);
        if (std::isnan(want)) {
          ASSERT_TRUE(std::isnan(out[i])) << "x = " << x[start + i];
        } else {
          ASSERT_EQ(Bits(out[i]), Bits(want)) << "n = " << n << ", x = " << x[start + i];
        }
      }
    }
  }
}

TEST(FrexpTest, EqualsStdFrexp) {
  Rng rng(7);
  for (int i = 0; i < 20000; ++i) {
    const double x = std::exp((2 * rng.Uniform() - 1) * 740);
    int e1 = 0, e2 = 0;
    const double m1 = internal::Frexp(x, &e1);
    const double m2 = std::frexp(x, &e2);
    ASSERT_EQ(Bits(m1), Bits(m2)) << "x = " << x;
    ASSERT_EQ(e1, e2) << "x = " << x;
  }
}

}  // namespace

namespace hunting {
namespace {

// The order the kernels promise (core/hunting/mmrl_kernels.h), written plainly.
double ReferenceDot(const double* a, const double* b, int n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    s0 += a[j] * b[j];
    s1 += a[j + 1] * b[j + 1];
    s2 += a[j + 2] * b[j + 2];
    s3 += a[j + 3] * b[j + 3];
  }
  for (; j < n; ++j) s0 += a[j] * b[j];
  return (s0 + s1) + (s2 + s3);
}

TEST(MmrlKernelsTest, DotRowsGiveTheReferenceBitsOnEveryPath) {
  Rng rng(8);
  std::vector<DotRowsFn> paths = {&DotRowsSse2};
  if (CpuHasAvx()) paths.push_back(&DotRowsAvx);
  paths.push_back(BestMmrlKernels().dot_rows);
  for (int n : {1, 3, 4, 5, 7, 8, 49, 50}) {
    for (int rep = 0; rep < 200; ++rep) {
      std::vector<double> f(static_cast<size_t>(kNumActions) * n), v(n);
      for (double& x : f) x = rng.Uniform() * (rep % 2 ? 1.0 : 1e-200);
      for (double& x : v) x = (2 * rng.Uniform() - 1) * 10;
      if (rep == 0) v[0] = -0.0;
      for (DotRowsFn dot : paths) {
        double ev[kNumActions];
        dot(f.data(), v.data(), n, ev);
        for (int u = 0; u < kNumActions; ++u) {
          ASSERT_EQ(Bits(ev[u]), Bits(ReferenceDot(&f[static_cast<size_t>(u) * n], v.data(), n)))
              << "n = " << n << ", u = " << u;
        }
      }
    }
  }
}

// DotModules is DotRows module after module, on every path.
TEST(MmrlKernelsTest, DotModulesGiveTheReferenceBitsOfEachModule) {
  Rng rng(9);
  std::vector<DotModulesFn> paths = {&DotModulesSse2};
  if (CpuHasAvx()) paths.push_back(&DotModulesAvx);
  paths.push_back(BestMmrlKernels().dot_modules);
  for (int n : {3, 8, 49, 50, 52}) {
    for (int m : {1, 4, 16}) {
      std::vector<double> f(static_cast<size_t>(m) * kNumActions * n),
          v(static_cast<size_t>(m) * n);
      for (double& x : f) x = rng.Uniform();
      for (double& x : v) x = (2 * rng.Uniform() - 1) * 10;
      for (DotModulesFn dot : paths) {
        std::vector<double> ev(static_cast<size_t>(m) * kNumActions);
        dot(f.data(), v.data(), n, m, ev.data());
        for (int i = 0; i < m; ++i) {
          for (int u = 0; u < kNumActions; ++u) {
            const double want = ReferenceDot(&f[(static_cast<size_t>(i) * kNumActions + u) * n],
                                             &v[static_cast<size_t>(i) * n], n);
            ASSERT_EQ(Bits(ev[i * kNumActions + u]), Bits(want))
                << "n = " << n << ", m = " << m << ", module " << i << ", u = " << u;
          }
        }
      }
    }
  }
}

// ActionValuesAvx is ActionValues' scalar loop over DotRows' sums (eq 32),
// bit for bit, for 2 and 4 modules of padded rows, scales and r's anywhere;
// GibbsWeightsAvx is FastGibbsWeights of that q (eq 33), ties included.
TEST(MmrlKernelsTest, ActionValuesAvxGivesTheScalarLoopsBits) {
  if (!CpuHasAvx()) GTEST_SKIP() << "no AVX on this CPU";
  Rng rng(15);
  constexpr int kStride = kCells + 3, kStates = 3;
  for (int m : {2, 4}) {
    for (int rep = 0; rep < 300; ++rep) {
      std::vector<double> f(static_cast<size_t>(m) * kNumActions * kStride, 0.0),
          v(static_cast<size_t>(m) * kStride, 0.0), scale(static_cast<size_t>(m) * kNumActions),
          r(static_cast<size_t>(m) * kStates * kNumActions), lambda(m);
      for (int row = 0; row < m * kNumActions; ++row) {
        for (int j = 0; j < kCells; ++j) f[static_cast<size_t>(row) * kStride + j] = rng.Uniform();
      }
      for (int i = 0; i < m; ++i) {
        for (int j = 0; j < kCells; ++j)
          v[static_cast<size_t>(i) * kStride + j] = 20 * rng.Uniform() - 10;
      }
      for (double& x : scale) x = rep % 3 ? rng.Uniform() : 0x1p-60 * rng.Uniform();
      for (double& x : r) x = 12 * rng.Uniform() - 2;
      for (double& x : lambda) x = rep % 5 ? rng.Uniform() : 1e-300;
      if (rep % 7 == 0) {
        for (double& x : lambda) x = 0;  // q all zero: five tied maxima
      }
      const int state = rep % kStates;
      const double gamma = 0.9;
      double q[kNumActions];
      ActionValuesAvx(f.data(), v.data(), m, scale.data(), &r[state * kNumActions],
                      static_cast<size_t>(kStates) * kNumActions, lambda.data(), gamma, q);
      double want[kNumActions] = {};
      for (int i = 0; i < m; ++i) {
        const double* ri = &r[(static_cast<size_t>(i) * kStates + state) * kNumActions];
        for (int u = 0; u < kNumActions; ++u) {
          const double ev = ReferenceDot(&f[(static_cast<size_t>(i) * kNumActions + u) * kStride],
                                         &v[static_cast<size_t>(i) * kStride], kCells);
          const double ev_iu = scale[i * kNumActions + u] * ev;
          want[u] += lambda[i] * (ri[u] + gamma * ev_iu);
        }
      }
      for (int u = 0; u < kNumActions; ++u) {
        ASSERT_EQ(Bits(q[u]), Bits(want[u])) << "m = " << m << ", rep " << rep << ", u = " << u;
      }
      // GibbsWeightsAvx: FastGibbsWeights of that q, in the same registers
      // (beta 1e4 sends arguments off the lanes' range).
      const double beta = rep % 4 == 3 ? 1e4 : (rep % 2 ? 1.0 : 3.5);
      double w[kNumActions], w_ref[kNumActions];
      const double sum = GibbsWeightsAvx(
          f.data(), v.data(), m, scale.data(), &r[state * kNumActions],
          static_cast<size_t>(kStates) * kNumActions, lambda.data(), gamma, beta, w);
      const double sum_ref = FastGibbsWeights(want, kNumActions, beta, w_ref);
      ASSERT_EQ(Bits(sum), Bits(sum_ref)) << "m = " << m << ", rep " << rep;
      for (int u = 0; u < kNumActions; ++u) ASSERT_EQ(Bits(w[u]), Bits(w_ref[u])) << "u = " << u;
    }
  }
}

// The four-lane exps (MmrlAgent's Gibbs weights and prior, flat Q's weights)
// give FastExp's and DetExp's bits on every path, in place or not, for
// arguments on and off the lanes' range (706), 0 and NaN.
TEST(MmrlKernelsTest, Exp4KernelsGiveTheScalarBitsOnEveryPath) {
  Rng rng(14);
  std::vector<Exp4Fn> fast = {&FastExp4Sse2}, det = {&DetExp4Sse2};
  if (CpuHasAvx()) {
    fast.push_back(&FastExp4Avx);
    det.push_back(&DetExp4Avx);
  }
  fast.push_back(BestMmrlKernels().fast_exp4);
  det.push_back(BestMmrlKernels().det_exp4);
  for (int rep = 0; rep < 20000; ++rep) {
    double x[4];
    for (double& a : x) a = rep % 2 ? 60 * rng.Uniform() - 50 : 1500 * rng.Uniform() - 750;
    if (rep % 7 == 0) x[rep % 4] = 0.0;
    if (rep % 101 == 0) x[rep % 4] = std::numeric_limits<double>::quiet_NaN();
    for (int path = 0; path < static_cast<int>(fast.size()); ++path) {
      double out[4], in_place[4] = {x[0], x[1], x[2], x[3]};
      fast[path](x, out);
      fast[path](in_place, in_place);
      for (int j = 0; j < 4; ++j) {
        ASSERT_EQ(Bits(out[j]), Bits(FastExp(x[j]))) << "path " << path << ", x = " << x[j];
        ASSERT_EQ(Bits(in_place[j]), Bits(out[j]));
      }
      det[path](x, out);
      for (int j = 0; j < 4; ++j) {
        ASSERT_EQ(Bits(out[j]), Bits(DetExp(x[j]))) << "path " << path << ", x = " << x[j];
      }
    }
  }
}

// MmrlAgent stores the hunting task's rows of 49 as 52 (three zeros, so that
// every row starts on 32 bytes; core/hunting/mmrl_discrete.h): the padded
// sums are the unpadded ones, bit for bit, on every path.
TEST(MmrlKernelsTest, PaddingRowsOf49WithThreeZerosKeepsTheirBits) {
  Rng rng(10);
  std::vector<DotModulesFn> paths = {&DotModulesSse2};
  if (CpuHasAvx()) paths.push_back(&DotModulesAvx);
  paths.push_back(BestMmrlKernels().dot_modules);
  constexpr int kN = kCells, kStride = kCells + 3, kM = 4;
  for (int rep = 0; rep < 100; ++rep) {
    std::vector<double> f(static_cast<size_t>(kM) * kNumActions * kStride, 0.0),
        v(static_cast<size_t>(kM) * kStride, 0.0);
    for (int row = 0; row < kM * kNumActions; ++row) {
      for (int j = 0; j < kN; ++j) f[static_cast<size_t>(row) * kStride + j] = rng.Uniform();
    }
    for (int i = 0; i < kM; ++i) {
      for (int j = 0; j < kN; ++j)
        v[static_cast<size_t>(i) * kStride + j] = 20 * rng.Uniform() - 10;
    }
    for (DotModulesFn dot : paths) {
      double ev[kM * kNumActions];
      dot(f.data(), v.data(), kStride, kM, ev);
      for (int i = 0; i < kM; ++i) {
        for (int u = 0; u < kNumActions; ++u) {
          const double want = ReferenceDot(&f[(static_cast<size_t>(i) * kNumActions + u) * kStride],
                                           &v[static_cast<size_t>(i) * kStride], kN);
          ASSERT_EQ(Bits(ev[i * kNumActions + u]), Bits(want)) << "module " << i << ", u = " << u;
        }
      }
    }
  }
}

// Flat Q keeps each state's Gibbs weights with its Q row: its actions are the
// ones SampleGibbs draws from the row with the same engine, step after step.
TEST(FlatQAgentTest, StoredGibbsWeightsMatchSampleGibbsOverTheRow) {
  constexpr uint64_t kSeed = 11;
  FlatQOptions options;
  options.beta = 2.0;
  FlatQAgent agent(options, kCells, kSeed);
  Rng reference(kSeed);
  Rng world(12);
  for (int step = 0; step < 20000; ++step) {
    const int s = 1 + static_cast<int>(world.UniformInt(kCells - 1));
    double q[kNumActions];
    for (int u = 0; u < kNumActions; ++u) q[u] = agent.q(s, u);
    const int want = SampleGibbs(q, kNumActions, options.beta, reference);
    const int a = agent.Act(s);
    ASSERT_EQ(a, want) << "step " << step;
    const int next = static_cast<int>(world.UniformInt(kCells));
    // Rewards that make the chosen action the row's maximum at times and not at others.
    const double r = world.Uniform() < 0.3 ? 10.0 : -1.0;
    agent.Update({s, a, r, next, next == 0});
  }
}

}  // namespace
}  // namespace hunting
}  // namespace mmrl
