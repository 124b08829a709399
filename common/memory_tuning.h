// Large generation buffers (genotype matrices of tens of MB) would otherwise be mmap'ed and
// unmapped by malloc every generation, and each fresh page costs a fault: on a VM that is
// most of a 1000-gene MAP-Elites generation's master time. Serving them from the heap and
// keeping freed memory for the next generation removes that (2.6x eval/s measured on the
// 1000-DoF arm, batch 16,384).
#pragma once

namespace qdfleet {

// Call once at program start, before the big allocations.
void keep_large_buffers_in_the_heap();

}  // namespace qdfleet
