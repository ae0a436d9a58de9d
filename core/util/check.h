// Always-on invariant checks. A failed check is a bug in mmrl-farm, never a
// user error: user input is validated and reported through status values
// before it reaches core. The check prints the condition, the location and a
// message, then aborts, in every build type.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace mmrl::internal {

[[noreturn]] inline void CheckFailed(const char* cond, const char* file, int line,
                                     const std::string& msg) {
  std::fprintf(stderr, "%s:%d: check failed: %s %s\n", file, line, cond, msg.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace mmrl::internal

// MMRL_CHECK(cond) or MMRL_CHECK(cond, "message " + std::to_string(value)).
#define MMRL_CHECK(cond, ...)                                                             \
  do {                                                                                    \
    if (!(cond)) [[unlikely]] {                                                           \
      ::mmrl::internal::CheckFailed(#cond, __FILE__, __LINE__, std::string{__VA_ARGS__}); \
    }                                                                                     \
  } while (0)
