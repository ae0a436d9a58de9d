// The process exit codes of every mmrl binary (`mmrl` and each of its
// commands, mmrl-coordinator, mmrl-worker), defined once. Scripts can rely on:
//   0  success (for the two servers: stopped by a signal)
//   1  the command ran and failed (I/O or database error, a run failed)
//   2  bad usage: unknown command or flag, bad value, bad sweep or config;
//      nothing was written
#pragma once

namespace mmrl {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

}  // namespace mmrl
