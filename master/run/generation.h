// The steps of a generation, the same wherever it is scored: the master (both scheduler
// modes; master.h) and the emitter tests (tests/emitters/emitter_fixture.h) go through them.
//   ask (Emitter::ask) -> cut_to_budget -> score -> tell_and_count -> evaluations counted
// The master scores over the fleet and, in asynchronous mode, tells one unit at a time;
// run_generation() is the whole of it in one call, for a scoring function at hand.
#pragma once

#include <cstdint>
#include <functional>

#include "master/archive/archive.h"
#include "master/archive/candidate_batch.h"
#include "master/emitters/emitter.h"
#include "master/run/experiment.h"

namespace qdfleet {

// The seed of candidate `index` of batch `batch`'s episode (common to every worker; in
// synchronous mode the batch is the generation).
int64_t episode_seed(uint64_t experiment_seed, uint64_t batch, int index);

// Evaluates a batch of generation `generation` (its episode seeds are those the master gives:
// episode_seed(config.seed, generation, candidate)).
using Scoring = std::function<Evaluations(const CandidateBatch& candidates, uint64_t generation)>;

// The first `budget` candidates (all of them when there are fewer).
void cut_to_budget(CandidateBatch& candidates, uint64_t budget);

// What the algorithm spends on `evaluations` of `candidates` (the paper's evaluations, the
// environment steps: counted before the emitter sees them), then the emitter's tell().
InsertStats tell_and_count(Experiment& e, uint64_t generation, const CandidateBatch& candidates,
                           const Evaluations& evaluations);

// A whole generation: ask, cut to at most `budget` evaluations, score, tell and count, and
// the generation and its evaluations counted.
InsertStats run_generation(Experiment& e, const Scoring& score, uint64_t budget);

}  // namespace qdfleet
