// Wall-clock timing shared by the benchmark harnesses.
#pragma once

#include <chrono>

namespace mmrl::bench {

using Clock = std::chrono::steady_clock;

// Seconds elapsed since `since`.
inline double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

}  // namespace mmrl::bench
