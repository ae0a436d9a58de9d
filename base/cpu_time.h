// CPU time from the kernel's per-thread and per-process clocks, s: where a
// command's CPU went (`mmrl run-sweep`'s and `mmrl local`'s cpu: lines, the
// benchmarks).
#pragma once

#include <ctime>

namespace mmrl {

// CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID).
inline double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// CPU time of the whole process, every thread (CLOCK_PROCESS_CPUTIME_ID).
inline double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace mmrl
