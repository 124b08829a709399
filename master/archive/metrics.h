// QD metrics of an archive (SPEC §2).
#pragma once

#include "master/archive/archive.h"

namespace qdfleet {

struct Metrics {
  double coverage = 0;     // percent of cells filled
  double qd_score = 0;     // sum over filled cells of (fitness + qd_offset)
  double max_fitness = -std::numeric_limits<double>::infinity();  // -inf when empty
  int filled = 0;
};

Metrics compute_metrics(const Archive& archive, double qd_offset);

}  // namespace qdfleet
