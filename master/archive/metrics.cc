#include "master/archive/metrics.h"

#include <algorithm>

namespace qdfleet {

Metrics compute_metrics(const Archive& archive, double qd_offset) {
  Metrics m;
  const Eigen::VectorXd& fitness = archive.fitness();
  // Ascending cell order, so the QD score's rounding does not depend on insertion order.
  for (int cell = 0; cell < archive.cells(); ++cell) {
    if (!archive.is_filled(cell)) continue;
    ++m.filled;
    m.qd_score += fitness[cell] + qd_offset;
    m.max_fitness = std::max(m.max_fitness, fitness[cell]);
  }
  m.coverage = 100.0 * m.filled / archive.cells();
  return m;
}

}  // namespace qdfleet
