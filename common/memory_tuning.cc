#include "common/memory_tuning.h"

#include <malloc.h>

namespace qdfleet {

void keep_large_buffers_in_the_heap() {
  // Allocations below 1 GiB come from the heap, and up to 1 GiB of freed memory stays there.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

}  // namespace qdfleet
