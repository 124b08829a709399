// A directory of CVT centroids, each file keyed by every input that determines them (cells,
// samples, iterations, bounds, the key of their draws, and the k-means version), so that a
// repeated experiment loads its centroids instead of running k-means again. A loaded set is
// the computed one bit for bit; a file that is damaged or holds other inputs is recomputed
// and rewritten, with a warning, and a directory that cannot be written costs only the
// warning: the cache never changes a run, it only skips work.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

#include "master/archive/cell_locator.h"

namespace qdfleet {

struct CvtCacheResult {
  std::shared_ptr<CvtLocator> locator;
  bool loaded = false;   // from the cache (else computed)
  std::string file;      // the cache file of these inputs
  std::string warning;   // why the cache was not used or not written; empty when all went well
};

// The CvtLocator of these inputs (as its constructor takes them), from `dir` when it holds
// them, else computed and written there (the directory is created). Throws ConfigError as
// the constructor does.
CvtCacheResult cached_cvt(const std::string& dir, int cells, int samples, int max_iterations,
                          const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, uint64_t key,
                          const CvtLocator::Progress& progress = {});

}  // namespace qdfleet
