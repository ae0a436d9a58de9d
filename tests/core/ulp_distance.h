// The distance in units in the last place between two doubles of one sign:
// the bound the math tests of core/util/ check (det_math_test, fast_math_test).
#pragma once

#include <cstdint>
#include <cstring>

namespace mmrl {

inline int64_t UlpDistance(double a, double b) {
  int64_t ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  return ia > ib ? ia - ib : ib - ia;
}

}  // namespace mmrl
