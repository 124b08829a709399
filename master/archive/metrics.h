// QD metrics of an archive: coverage = 100 * filled / cells, QD score = sum over the
// elites of (fitness + qd_offset), the offset making every fitness positive as the QD score
// requires (Lim et al. 2022), and the best fitness.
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
