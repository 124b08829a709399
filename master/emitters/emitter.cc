#include "master/emitters/emitter.h"

namespace qdfleet {

Evaluations Evaluations::slice(int first, int count) const {
  Evaluations e;
  e.fitness = fitness.segment(first, count);
  e.descriptors = descriptors.middleCols(first, count);
  e.valid.assign(valid.begin() + first, valid.begin() + first + count);
  return e;
}

EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations,
                      const std::vector<int>& indices) {
  EvaluatedBatch b;
  const int n = static_cast<int>(indices.size());
  b.genotypes.resize(candidates.genotype_dim(), n);
  b.fitness.resize(n);
  b.descriptors.resize(evaluations.descriptors.rows(), n);
  b.valid.resize(n);
  for (int j = 0; j < n; ++j) {
    const int i = indices[j];
    b.genotypes.col(j) = candidates.genotype(i);
    b.fitness[j] = evaluations.fitness[i];
    b.descriptors.col(j) = evaluations.descriptors.col(i);
    b.valid[j] = evaluations.valid[i];
  }
  return b;
}

EvaluatedBatch offers(const CandidateBatch& candidates, const Evaluations& evaluations) {
  EvaluatedBatch b;
  b.genotypes = candidates.genotypes();
  b.fitness = evaluations.fitness;
  b.descriptors = evaluations.descriptors;
  b.valid = evaluations.valid;
  return b;
}

}  // namespace qdfleet
