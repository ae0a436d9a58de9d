#include "stats/betting_cs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace mmrl::stats {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTheta = 0.5;  // the hedge's weight on K+ (WSR 2024, Sec. 4)

[[noreturn]] void Fail(const char* what, double value) {
  std::fprintf(stderr, "stats: BettingCs: %s (%g)\n", what, value);
  std::abort();
}

}  // namespace

BettingCs::BettingCs(BettingCsOptions options) : options_(std::move(options)) {
  const BettingCsOptions& o = options_;
  if (!(o.lo < o.hi) || !std::isfinite(o.lo) || !std::isfinite(o.hi)) Fail("needs lo < hi", o.hi);
  if (!(o.alpha > 0 && o.alpha < 1)) Fail("alpha is outside (0, 1)", o.alpha);
  if (o.grid < 2) Fail("grid must be >= 2", o.grid);
  if (!(o.truncation > 0 && o.truncation < 1)) Fail("truncation is outside (0, 1)", o.truncation);
  log_threshold_ = std::log(1 / (o.alpha * kTheta));
  const int g = o.grid;
  k_plus_.assign(g + 1, 1.0);
  k_minus_.assign(g + 1, 1.0);
  cap_plus_.resize(g + 1);
  cap_minus_.resize(g + 1);
  for (int j = 0; j <= g; ++j) {
    const double m = static_cast<double>(j) / g;
    cap_plus_[j] = j == 0 ? kInf : o.truncation / m;
    cap_minus_[j] = j == g ? kInf : o.truncation / (1 - m);
  }
  first_ = 0;
  last_ = g;
  for (double c : o.thresholds) watches_.push_back({c, (c - o.lo) / (o.hi - o.lo)});
}

double BettingCs::Bet() const {
  // s2_{t-1} and the predictable plug-in l_t, t = t_ + 1 (the observation to come).
  const double s2 = (0.25 + sum_sq_dev_) / static_cast<double>(t_ + 1);
  const auto t = static_cast<double>(t_ + 1);
  // Not truncated here: the truncation is per candidate mean, c / m and
  // c / (1 - m), which keeps every factor of K+ and K- above 1 - c > 0.
  return std::sqrt(2 * std::log(2 / options_.alpha) / (s2 * t * std::log(1 + t)));
}

void BettingCs::Add(double x) {
  const BettingCsOptions& o = options_;
  if (!(x >= o.lo && x <= o.hi)) Fail("observation outside [lo, hi]", x);
  const double y = std::clamp((x - o.lo) / (o.hi - o.lo), 0.0, 1.0);
  const double bet = Bet();

  for (Watch& w : watches_) {
    if (w.m < 0 || w.m > 1) continue;
    const double l_plus = w.m > 0 ? std::min(bet, o.truncation / w.m) : bet;
    const double l_minus = w.m < 1 ? std::min(bet, o.truncation / (1 - w.m)) : bet;
    w.log_k_plus += std::log1p(l_plus * (y - w.m));
    w.log_k_minus += std::log1p(-l_minus * (y - w.m));
    w.sup_log_k_plus = std::max(w.sup_log_k_plus, w.log_k_plus);
    w.sup_log_k_minus = std::max(w.sup_log_k_minus, w.log_k_minus);
  }

  // The moment estimates after y_t (WSR 2024's mu_t and sigma^2_t).
  ++t_;
  sum_y_ += y;
  const double mu = (0.5 + sum_y_) / static_cast<double>(t_ + 1);
  sum_sq_dev_ += (y - mu) * (y - mu);

  if (empty_) return;
  const double inv_g = 1.0 / o.grid;
  double* kp = k_plus_.data();
  double* km = k_minus_.data();
  const double* cp = cap_plus_.data();
  const double* cm = cap_minus_.data();
  for (int j = first_; j <= last_; ++j) {
    const double d = y - j * inv_g;
    kp[j] *= 1 + std::min(bet, cp[j]) * d;
    km[j] *= 1 - std::min(bet, cm[j]) * d;
  }
  const double threshold = std::exp(log_threshold_);
  int first = first_, last = last_;
  while (first <= last && (kp[first] >= threshold || km[first] >= threshold)) ++first;
  while (last >= first && (kp[last] >= threshold || km[last] >= threshold)) --last;
  if (first > last) {
    empty_ = true;
    return;
  }
  first_ = first;
  last_ = last;
}

double BettingCs::mean() const {
  if (t_ == 0) return std::nan("");
  return options_.lo + (options_.hi - options_.lo) * sum_y_ / static_cast<double>(t_);
}

Interval BettingCs::interval() const {
  const BettingCsOptions& o = options_;
  const double lo_m = first_ > 0 ? static_cast<double>(first_ - 1) / o.grid : 0.0;
  const double hi_m = last_ < o.grid ? static_cast<double>(last_ + 1) / o.grid : 1.0;
  return {o.lo + (o.hi - o.lo) * lo_m, o.lo + (o.hi - o.lo) * hi_m};
}

const BettingCs::Watch& BettingCs::Find(double c) const {
  for (const Watch& w : watches_) {
    if (w.c == c) return w;
  }
  Fail("p-value asked at a mean that is no threshold given", c);
}

double BettingCs::PValueBelow(double c) const {
  const Watch& w = Find(c);
  if (w.m < 0) return 0;
  if (w.m >= 1) return 1;
  return std::min(1.0, std::exp(-(std::log(kTheta) + w.sup_log_k_plus)));
}

double BettingCs::PValueAbove(double c) const {
  const Watch& w = Find(c);
  if (w.m > 1) return 0;
  if (w.m <= 0) return 1;
  return std::min(1.0, std::exp(-(std::log(1 - kTheta) + w.sup_log_k_minus)));
}

}  // namespace mmrl::stats
