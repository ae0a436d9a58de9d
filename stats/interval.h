// An interval [lo, hi] of a confidence sequence, in the statistic's own units.
//
// Every confidence sequence (CS) of stats/ reports its *running intersection*:
// the interval after n observations is the intersection of the intervals after
// 1, 2, ..., n. A CS at level alpha covers the true parameter at every n at
// once with probability >= 1 - alpha (time-uniform coverage, from Ville's
// inequality for a non-negative supermartingale; Ramdas, Grunwald, Vovk &
// Shafer 2023, Statist. Sci. 38(4)), so the intersection does too, and it
// never grows when more seeds arrive.
#pragma once

namespace mmrl::stats {

struct Interval {
  double lo = 0;
  double hi = 0;

  bool Contains(double x) const { return lo <= x && x <= hi; }
  double Width() const { return hi - lo; }
};

}  // namespace mmrl::stats
