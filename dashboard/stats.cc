#include "dashboard/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/util/rng.h"

namespace mmrl::dashboard {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Continued fraction of the incomplete beta function, evaluated by the
// modified Lentz method (converges fast for x < (a+1)/(a+b+2)).
double BetaContinuedFraction(double x, double a, double b) {
  constexpr double kTiny = 1e-300;
  constexpr double kEps = 1e-16;
  double c = 1.0;
  double d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 1000; ++m) {
    const double m2 = 2.0 * m;
    // Even step.
    double num = m * (b - m) * x / ((a - 1.0 + m2) * (a + m2));
    d = 1.0 + num * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    // Odd step.
    num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + 1.0 + m2));
    d = 1.0 + num * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + num / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < kEps) break;
  }
  return h;
}

// Solves cdf(t) = p for t >= 0 by bisection (cdf increasing, cdf(0) = 1/2).
template <typename Cdf>
double InvertUpperHalf(double p, Cdf cdf) {
  double lo = 0, hi = 1;
  while (cdf(hi) < p && hi < 1e300) hi *= 2;
  for (int i = 0; i < 2000 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Quantile q in [0, 1] of sorted values, linear interpolation between order
// statistics (type 7).
double SortedQuantile(const std::vector<double>& sorted, double q) {
  const double h = (static_cast<double>(sorted.size()) - 1.0) * q;
  const size_t i = static_cast<size_t>(std::floor(h));
  if (i + 1 >= sorted.size()) return sorted.back();
  return sorted[i] + (h - static_cast<double>(i)) * (sorted[i + 1] - sorted[i]);
}

// P(B <= k) for B ~ Binomial(n, 1/2).
double BinomialHalfCdf(int k, int n) {
  if (k < 0) return 0;
  if (k >= n) return 1;
  double sum = 0;
  const double log_total = n * std::log(2.0);
  for (int i = 0; i <= k; ++i) {
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) -
                    log_total);
  }
  return std::min(1.0, sum);
}

}  // namespace

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double NormalQuantile(double p) {
  if (!(p > 0 && p < 1)) return kNaN;
  if (p == 0.5) return 0;
  const double t = InvertUpperHalf(std::max(p, 1 - p), NormalCdf);
  return p > 0.5 ? t : -t;
}

double RegularizedBeta(double x, double a, double b) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double log_front =
      std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(log_front);
  if (x < (a + 1.0) / (a + b + 2.0)) return front * BetaContinuedFraction(x, a, b) / a;
  return 1.0 - front * BetaContinuedFraction(1.0 - x, b, a) / b;
}

double StudentTCdf(double t, double df) {
  if (std::isnan(t) || !(df > 0)) return kNaN;
  if (std::isinf(t)) return t > 0 ? 1 : 0;
  const double tail = 0.5 * RegularizedBeta(df / (df + t * t), 0.5 * df, 0.5);
  return t > 0 ? 1.0 - tail : tail;
}

double StudentTQuantile(double p, double df) {
  if (!(p > 0 && p < 1) || !(df > 0)) return kNaN;
  if (p == 0.5) return 0;
  const double t =
      InvertUpperHalf(std::max(p, 1 - p), [df](double v) { return StudentTCdf(v, df); });
  return p > 0.5 ? t : -t;
}

MeanInterval StudentTInterval(std::span<const double> x, double level) {
  MeanInterval m;
  m.n = static_cast<int>(x.size());
  if (m.n == 0) {
    m.mean = m.sd = m.lo = m.hi = kNaN;
    return m;
  }
  m.mean = std::accumulate(x.begin(), x.end(), 0.0) / m.n;
  if (m.n < 2) {
    m.sd = m.lo = m.hi = kNaN;
    return m;
  }
  double ss = 0;
  for (double v : x) ss += (v - m.mean) * (v - m.mean);
  m.sd = std::sqrt(ss / (m.n - 1));
  const double half = StudentTQuantile(0.5 + 0.5 * level, m.n - 1) * m.sd / std::sqrt(m.n);
  m.lo = m.mean - half;
  m.hi = m.mean + half;
  return m;
}

Interval BootstrapMeanInterval(std::span<const double> x, double level, int resamples,
                               uint64_t seed) {
  if (x.empty() || resamples < 1) return {kNaN, kNaN};
  Rng rng(seed);
  const auto n = static_cast<uint32_t>(x.size());
  std::vector<double> means(static_cast<size_t>(resamples));
  for (double& mean : means) {
    double sum = 0;
    for (uint32_t i = 0; i < n; ++i) sum += x[rng.UniformInt(n)];
    mean = sum / n;
  }
  std::sort(means.begin(), means.end());
  return {SortedQuantile(means, 0.5 - 0.5 * level), SortedQuantile(means, 0.5 + 0.5 * level)};
}

Interval WilsonInterval(int k, int n, double level) {
  if (n < 1 || k < 0 || k > n) return {kNaN, kNaN};
  const double z = NormalQuantile(0.5 + 0.5 * level);
  const double p = static_cast<double>(k) / n;
  const double denom = 1.0 + z * z / n;
  const double centre = (p + z * z / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / denom;
  // Clamp the rounding at the ends (k = 0 or k = n give exactly 0 or 1).
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

MedianInterval MedianWithInterval(std::vector<double> x, double level) {
  MedianInterval m;
  m.n = static_cast<int>(x.size());
  m.lo = m.hi = kNaN;
  if (m.n == 0) {
    m.median = kNaN;
    return m;
  }
  std::sort(x.begin(), x.end());
  const size_t n = x.size();
  m.median = n % 2 == 1 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
  if (n % 2 == 0 && std::isinf(x[n / 2])) m.median = kInf;  // avoid inf - inf style NaNs
  for (int j = m.n / 2; j >= 1; --j) {
    const double coverage = 1.0 - 2.0 * BinomialHalfCdf(j - 1, m.n);
    if (coverage >= level) {
      m.lo = x[static_cast<size_t>(j - 1)];
      m.hi = x[static_cast<size_t>(m.n - j)];
      m.coverage = coverage;
      break;
    }
  }
  return m;
}

MannWhitney MannWhitneyU(std::span<const double> x, std::span<const double> y) {
  MannWhitney r;
  r.n1 = static_cast<int>(x.size());
  r.n2 = static_cast<int>(y.size());
  if (r.n1 == 0 || r.n2 == 0) {
    r.p = r.u = r.a = r.r = kNaN;
    return r;
  }
  // Mid-ranks of the pooled sample.
  struct Item {
    double v;
    bool from_x;
  };
  std::vector<Item> all;
  all.reserve(x.size() + y.size());
  for (double v : x) all.push_back({v, true});
  for (double v : y) all.push_back({v, false});
  std::sort(all.begin(), all.end(), [](const Item& a, const Item& b) { return a.v < b.v; });
  const double n = static_cast<double>(all.size());
  double rank_sum_x = 0, tie_term = 0;
  bool ties = false;
  for (size_t i = 0; i < all.size();) {
    size_t j = i;
    while (j < all.size() && all[j].v == all[i].v) ++j;
    const double t = static_cast<double>(j - i);
    const double mid_rank = 0.5 * (static_cast<double>(i + 1) + static_cast<double>(j));
    for (size_t k = i; k < j; ++k) {
      if (all[k].from_x) rank_sum_x += mid_rank;
    }
    if (t > 1) {
      ties = true;
      tie_term += t * t * t - t;
    }
    i = j;
  }
  const double n1 = r.n1, n2 = r.n2;
  r.u = rank_sum_x - n1 * (n1 + 1) / 2;
  r.a = r.u / (n1 * n2);
  r.r = 2 * r.a - 1;
  const double u_max = std::max(r.u, n1 * n2 - r.u);
  if (!ties && r.n1 + r.n2 <= 60) {
    // Null distribution of U: the coefficients of the Gaussian binomial
    // [n1+n2 choose n1]_q, built as prod_{i=1..n1} (1 - q^{n2+i}) / (1 - q^i);
    // after step i the polynomial is [n2+i choose i]_q, so each division is exact.
    const int m = r.n1, k = r.n2;
    std::vector<double> c{1.0};
    c.resize(static_cast<size_t>(m * k + 1), 0.0);
    for (int i = 1; i <= m; ++i) {
      for (int e = m * k; e >= k + i; --e) c[e] -= c[e - k - i];  // * (1 - q^{k+i})
      for (int e = i; e <= m * k; ++e) c[e] += c[e - i];          // / (1 - q^i)
    }
    const double total = std::accumulate(c.begin(), c.end(), 0.0);
    double upper = 0;  // P(U >= u_max)
    for (int e = static_cast<int>(std::ceil(u_max)); e <= m * k; ++e) upper += c[e];
    r.p = std::min(1.0, 2.0 * upper / total);
    r.exact = true;
    return r;
  }
  const double mu = n1 * n2 / 2;
  const double var = n1 * n2 / 12 * ((n + 1) - tie_term / (n * (n - 1)));
  if (!(var > 0)) {
    r.p = 1;
    return r;
  }
  const double z = (u_max - mu - 0.5) / std::sqrt(var);
  r.p = std::min(1.0, std::erfc(z / std::sqrt(2.0)));  // 2 (1 - Phi(z))
  return r;
}

SignedRank WilcoxonSignedRank(std::span<const double> x, std::span<const double> y) {
  SignedRank r;
  r.n = static_cast<int>(std::min(x.size(), y.size()));
  if (r.n == 0 || x.size() != y.size()) {
    r.w_plus = r.p = r.a = r.r = kNaN;
    return r;
  }
  std::vector<double> d;  // the nonzero differences
  int positive = 0, zero = 0;
  for (int i = 0; i < r.n; ++i) {
    const double v = x[i] - y[i];
    if (v == 0) {
      ++zero;
      continue;
    }
    positive += v > 0 ? 1 : 0;
    d.push_back(v);
  }
  r.a = (positive + 0.5 * zero) / r.n;
  r.nonzero = static_cast<int>(d.size());
  if (d.empty()) {
    r.r = 0;
    return r;  // p = 1: no pair tells the two apart
  }
  std::sort(d.begin(), d.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
  double tie_term = 0;
  bool ties = false;
  for (size_t i = 0; i < d.size();) {
    size_t j = i;
    while (j < d.size() && std::abs(d[j]) == std::abs(d[i])) ++j;
    const double t = static_cast<double>(j - i);
    const double mid_rank = 0.5 * (static_cast<double>(i + 1) + static_cast<double>(j));
    for (size_t k = i; k < j; ++k) {
      if (d[k] > 0) r.w_plus += mid_rank;
    }
    if (t > 1) {
      ties = true;
      tie_term += t * t * t - t;
    }
    i = j;
  }
  const int n = r.nonzero;
  const double total = n * (n + 1) / 2.0;
  r.r = (2 * r.w_plus - total) / total;
  const double w_max = std::max(r.w_plus, total - r.w_plus);
  if (!ties && n <= 60) {
    // Null distribution: each rank 1..n is in W+ with probability 1/2, so
    // P(W+ = w) = #{subsets of {1..n} summing to w} / 2^n.
    const int top = n * (n + 1) / 2;
    std::vector<double> c{1.0};
    c.resize(static_cast<size_t>(top + 1), 0.0);
    for (int k = 1; k <= n; ++k) {
      for (int w = top; w >= k; --w) c[w] += c[w - k];
    }
    double upper = 0;  // P(W+ >= w_max)
    for (int w = static_cast<int>(std::ceil(w_max)); w <= top; ++w) upper += c[w];
    r.p = std::min(1.0, 2.0 * upper / std::ldexp(1.0, n));
    r.exact = true;
    return r;
  }
  const double mu = total / 2;
  const double var = n * (n + 1.0) * (2.0 * n + 1) / 24 - tie_term / 48;
  if (!(var > 0)) return r;  // p = 1
  const double z = (w_max - mu - 0.5) / std::sqrt(var);
  r.p = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return r;
}

double InterquartileMean(std::vector<double> x) {
  const size_t n = x.size();
  if (n == 0) return kNaN;
  std::sort(x.begin(), x.end());
  // Value i (0-based) holds the mass [i, i + 1) of [0, n); keep [n/4, 3n/4).
  const double lo = 0.25 * n, hi = 0.75 * n;
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const double w = std::min<double>(i + 1, hi) - std::max<double>(i, lo);
    if (w > 0) sum += w * x[i];
  }
  return sum / (hi - lo);
}

Interval BootstrapIqmInterval(std::span<const double> x, double level, int resamples,
                              uint64_t seed) {
  if (x.empty() || resamples < 1) return {kNaN, kNaN};
  Rng rng(seed);
  const auto n = static_cast<uint32_t>(x.size());
  std::vector<double> iqms(static_cast<size_t>(resamples)), sample(n);
  for (double& iqm : iqms) {
    for (uint32_t i = 0; i < n; ++i) sample[i] = x[rng.UniformInt(n)];
    iqm = InterquartileMean(sample);
  }
  std::sort(iqms.begin(), iqms.end());
  return {SortedQuantile(iqms, 0.5 - 0.5 * level), SortedQuantile(iqms, 0.5 + 0.5 * level)};
}

namespace {

double UOverNm(std::span<const double> x, std::span<const double> y) {
  double u = 0;
  for (double a : x) {
    for (double b : y) u += a > b ? 1.0 : a == b ? 0.5 : 0.0;
  }
  return u / (static_cast<double>(x.size()) * static_cast<double>(y.size()));
}

}  // namespace

Improvement ProbabilityOfImprovement(std::span<const double> x, std::span<const double> y,
                                     double level, int resamples, uint64_t seed) {
  if (x.empty() || y.empty() || resamples < 1) return {kNaN, {kNaN, kNaN}};
  Improvement out;
  out.p = UOverNm(x, y);
  Rng rng(seed);
  const auto n = static_cast<uint32_t>(x.size()), m = static_cast<uint32_t>(y.size());
  std::vector<double> ps(static_cast<size_t>(resamples)), xs(n), ys(m);
  for (double& p : ps) {
    for (uint32_t i = 0; i < n; ++i) xs[i] = x[rng.UniformInt(n)];
    for (uint32_t j = 0; j < m; ++j) ys[j] = y[rng.UniformInt(m)];
    p = UOverNm(xs, ys);
  }
  std::sort(ps.begin(), ps.end());
  out.ci = {SortedQuantile(ps, 0.5 - 0.5 * level), SortedQuantile(ps, 0.5 + 0.5 * level)};
  return out;
}

double SmallestDetectableEffect(int n1, int n2, double alpha, double power) {
  const int df = n1 + n2 - 2;
  if (n1 < 1 || n2 < 1 || df < 1) return kNaN;
  return (StudentTQuantile(1 - alpha / 2, df) + StudentTQuantile(power, df)) *
         std::sqrt(1.0 / n1 + 1.0 / n2);
}

double DkwHalfWidth(int n, double level) {
  if (n < 1) return kNaN;
  return std::sqrt(std::log(2 / (1 - level)) / (2.0 * n));
}

}  // namespace mmrl::dashboard
