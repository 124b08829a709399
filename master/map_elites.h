// MAP-Elites (Mouret & Clune 2015) with Iso+LineDD variation: generation 0 (or any
// generation that finds the archive empty) samples uniform random genotypes; afterwards
// each child comes from two parents drawn uniformly from the filled cells.
#pragma once

#include "config.pb.h"
#include "emitter.h"
#include "task_spec.h"

namespace qdfleet {

class MapElitesEmitter final : public Emitter {
 public:
  MapElitesEmitter(const config::MapElites& config, const TaskSpec& spec, uint64_t seed);
  Eigen::MatrixXf ask(uint64_t generation, const Archive& archive) override;
  InsertStats tell(uint64_t generation, const EvaluatedBatch& batch, Archive& archive) override;

 private:
  int batch_size_;
  int initial_population_;
  float iso_sigma_, line_sigma_;
  Eigen::VectorXf lower_, upper_;
  uint64_t seed_;
};

}  // namespace qdfleet
