#include "server/farm/malloc_tuning.h"

#include <malloc.h>

namespace mmrl::farm {

void TuneMallocForBulkBuffers() {
  // mallopt returns 0 on failure; the defaults then stay, which is only slower.
  (void)mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMmapThresholdBytes));
  (void)mallopt(M_TRIM_THRESHOLD, static_cast<int>(kTrimThresholdBytes));
}

}  // namespace mmrl::farm
