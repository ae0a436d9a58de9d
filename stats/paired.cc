#include "stats/paired.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

namespace mmrl::stats {

SignCs::SignCs(double alpha, bool higher_is_better, std::vector<double> thresholds, BetaPrior prior)
    : higher_is_better_(higher_is_better), cs_(alpha, std::move(thresholds), prior) {}

void SignCs::AddPair(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) {
    std::fprintf(stderr, "stats: SignCs: a NaN value in a pair (%g, %g)\n", a, b);
    std::abort();
  }
  ++pairs_;
  if (a == b) return;  // a tie: dropped
  cs_.Add(higher_is_better_ ? a > b : a < b);
}

BettingCsOptions PairedMeanCs::DifferenceOptions(const BettingCsOptions& options) {
  BettingCsOptions d = options;
  d.lo = -(options.hi - options.lo);
  d.hi = options.hi - options.lo;
  return d;
}

PairedMeanCs::PairedMeanCs(const BettingCsOptions& options, bool higher_is_better)
    : lo_(options.lo),
      hi_(options.hi),
      higher_is_better_(higher_is_better),
      cs_(DifferenceOptions(options)) {}

void PairedMeanCs::AddPair(double a, double b) {
  if (!(a >= lo_ && a <= hi_ && b >= lo_ && b <= hi_)) {
    std::fprintf(stderr, "stats: PairedMeanCs: pair (%g, %g) outside [%g, %g]\n", a, b, lo_, hi_);
    std::abort();
  }
  cs_.Add(higher_is_better_ ? a - b : b - a);
}

}  // namespace mmrl::stats
