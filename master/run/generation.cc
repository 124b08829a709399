#include "master/run/generation.h"

#include "common/rng.h"

namespace qdfleet {

int64_t episode_seed(uint64_t experiment_seed, uint64_t batch, int index) {
  const uint64_t key = derive_key(experiment_seed, static_cast<uint64_t>(Stream::kEpisode), batch);
  return static_cast<int64_t>(stream_value(key, static_cast<uint64_t>(index)) >> 1);
}

void cut_to_budget(CandidateBatch& candidates, uint64_t budget) {
  if (static_cast<uint64_t>(candidates.size()) > budget) candidates.truncate(static_cast<int>(budget));
}

InsertStats tell_and_count(Experiment& e, uint64_t generation, const CandidateBatch& candidates,
                           const Evaluations& evaluations) {
  e.paper_evaluations += static_cast<uint64_t>(e.emitter->counted_evaluations(candidates));
  e.environment_steps += e.emitter->counted_environment_steps(candidates, evaluations);
  return e.emitter->tell(generation, candidates, evaluations, *e.archive);
}

InsertStats run_generation(Experiment& e, const Scoring& score, uint64_t budget) {
  const uint64_t generation = e.generation;
  CandidateBatch candidates = e.emitter->ask(generation, *e.archive);
  cut_to_budget(candidates, budget);
  const Evaluations evaluations = score(candidates, generation);
  const InsertStats stats = tell_and_count(e, generation, candidates, evaluations);
  e.generation += 1;
  e.evaluations += static_cast<uint64_t>(candidates.size());
  return stats;
}

}  // namespace qdfleet
