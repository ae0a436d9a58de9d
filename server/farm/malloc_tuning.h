// Process-wide glibc malloc settings for the farm's binaries.
//
// The farm allocates and frees large, short-lived buffers for every run: a
// run's decoded trials (~1 MB per 5 000 trials), its encoded messages, its
// results. Above glibc's mmap threshold each is a fresh mmap whose pages fault
// in on first touch and are unmapped again on free; on this VM a page fault
// costs about a microsecond, and `mmrl local` spent ~8% of its cycles in them
// (perf, sweeps/figure2.json). Raising the mmap and trim thresholds keeps such
// buffers in the heap, where freed memory is reused without faults; the price
// is up to kTrimThresholdBytes of freed memory kept per arena.
//
// Thread safety: call once at start, before other threads allocate.
#pragma once

#include <cstddef>

namespace mmrl::farm {

inline constexpr size_t kMmapThresholdBytes = 32 << 20;  // glibc's dynamic maximum
inline constexpr size_t kTrimThresholdBytes = 64 << 20;

// mallopt(M_MMAP_THRESHOLD / M_TRIM_THRESHOLD); a no-op if glibc refuses.
void TuneMallocForBulkBuffers();

}  // namespace mmrl::farm
