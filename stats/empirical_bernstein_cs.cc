#include "stats/empirical_bernstein_cs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace mmrl::stats {
namespace {

[[noreturn]] void Fail(const char* what, double value) {
  std::fprintf(stderr, "stats: EmpiricalBernsteinCs: %s (%g)\n", what, value);
  std::abort();
}

}  // namespace

EmpiricalBernsteinCs::EmpiricalBernsteinCs(EmpiricalBernsteinCsOptions options)
    : options_(std::move(options)) {
  const EmpiricalBernsteinCsOptions& o = options_;
  if (!(o.lo < o.hi) || !std::isfinite(o.lo) || !std::isfinite(o.hi)) Fail("needs lo < hi", o.hi);
  if (!(o.alpha > 0 && o.alpha < 1)) Fail("alpha is outside (0, 1)", o.alpha);
  if (!(o.truncation > 0 && o.truncation < 1)) Fail("truncation is outside (0, 1)", o.truncation);
  interval_ = {o.lo, o.hi};
  for (double c : o.thresholds) watches_.push_back({c, (c - o.lo) / (o.hi - o.lo)});
}

void EmpiricalBernsteinCs::Add(double x) {
  const EmpiricalBernsteinCsOptions& o = options_;
  if (!(x >= o.lo && x <= o.hi)) Fail("observation outside [lo, hi]", x);
  const double y = std::clamp((x - o.lo) / (o.hi - o.lo), 0.0, 1.0);
  const double log_2_alpha = std::log(2 / o.alpha);

  // Predictable quantities from y_1..y_{t-1}: the bet and mu_{t-1}.
  const auto t = static_cast<double>(t_ + 1);
  const double s2 = (0.25 + sum_sq_dev_) / t;
  const double l = std::min(o.truncation, std::sqrt(2 * log_2_alpha / (s2 * t * std::log(1 + t))));
  const double mu_before = (0.5 + sum_y_) / t;
  const double v = (y - mu_before) * (y - mu_before);
  const double v_psi = v * (-std::log1p(-l) - l);

  ++t_;
  sum_y_ += y;
  const double mu = (0.5 + sum_y_) / static_cast<double>(t_ + 1);
  sum_sq_dev_ += (y - mu) * (y - mu);
  sum_l_ += l;
  sum_ly_ += l * y;
  sum_vpsi_ += v_psi;

  for (Watch& w : watches_) {
    const double log_e_plus = sum_ly_ - w.m * sum_l_ - sum_vpsi_;
    const double log_e_minus = w.m * sum_l_ - sum_ly_ - sum_vpsi_;
    w.sup_log_e_plus = std::max(w.sup_log_e_plus, log_e_plus);
    w.sup_log_e_minus = std::max(w.sup_log_e_minus, log_e_minus);
  }

  if (empty_) return;
  const double center = sum_ly_ / sum_l_;
  const double margin = (log_2_alpha + sum_vpsi_) / sum_l_;
  const double lo = std::max(interval_.lo, o.lo + (o.hi - o.lo) * std::max(0.0, center - margin));
  const double hi = std::min(interval_.hi, o.lo + (o.hi - o.lo) * std::min(1.0, center + margin));
  if (lo > hi) {
    empty_ = true;
    return;
  }
  interval_ = {lo, hi};
}

const EmpiricalBernsteinCs::Watch& EmpiricalBernsteinCs::Find(double c) const {
  for (const Watch& w : watches_) {
    if (w.c == c) return w;
  }
  Fail("p-value asked at a mean that is no threshold given", c);
}

double EmpiricalBernsteinCs::PValueBelow(double c) const {
  const Watch& w = Find(c);
  if (w.m < 0) return 0;
  if (w.m >= 1) return 1;
  return std::min(1.0, 2 * std::exp(-w.sup_log_e_plus));
}

double EmpiricalBernsteinCs::PValueAbove(double c) const {
  const Watch& w = Find(c);
  if (w.m > 1) return 0;
  if (w.m <= 0) return 1;
  return std::min(1.0, 2 * std::exp(-w.sup_log_e_minus));
}

}  // namespace mmrl::stats
