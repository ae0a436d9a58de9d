// The one root finder of stats/: the boundary of a confidence set
// {m : g(m) < 0} of a convex g, approached from the excluded side.
// Internal to stats/.
#pragma once

#include <cmath>

namespace mmrl::stats {

// A root of g between `excluded` (g >= 0 there) and `inside` (g < 0), for g
// convex and monotone between them, returned on the excluded side within
// 1e-12: the confidence set's boundary rounded outward. Newton steps from the
// excluded side stay on it for a convex g (the tangent lies below the curve);
// a step that is not finite or leaves the bracket is replaced by bisection.
template <class G, class DG>
double SolveFromExcluded(G g, DG dg, double excluded, double inside) {
  constexpr double kTolerance = 1e-12;
  double g_excluded = g(excluded);
  for (int iteration = 0; iteration < 200 && std::abs(inside - excluded) > kTolerance;
       ++iteration) {
    double x = excluded - g_excluded / dg(excluded);
    const bool in_bracket =
        excluded < inside ? (x > excluded && x < inside) : (x < excluded && x > inside);
    if (!std::isfinite(g_excluded) || !std::isfinite(x) || !in_bracket) {
      x = 0.5 * (excluded + inside);
    }
    const double gx = g(x);
    if (gx >= 0) {
      const bool tiny = std::abs(x - excluded) < kTolerance * 0.01;
      excluded = x;
      g_excluded = gx;
      if (tiny) break;
    } else {
      inside = x;
    }
  }
  return excluded;
}

}  // namespace mmrl::stats
