// Everything the master optimises: config, task spec, archive, emitter and counters.
// Built fresh from a config, or restored from a checkpoint.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "common/tasks/task_spec.h"
#include "master/archive/archive.h"
#include "master/archive/cell_locator.h"
#include "master/emitters/emitter.h"
#include "proto/checkpoint.pb.h"
#include "proto/config.pb.h"

namespace qdfleet {

// How an experiment is built on this machine.
struct SetupOptions {
  // Refuse a config whose memory estimate (memory_estimate.h) exceeds this; 0: the
  // machine's memory.
  uint64_t memory_limit = 0;
  // Hears the long set-up steps (CVT k-means), if set.
  CvtLocator::Progress progress;
  // CVT centroids are kept in and reused from this directory (master/archive/cvt_cache.h);
  // empty: computed every time.
  std::string cvt_cache_dir;
  // Hears what went wrong without stopping the set-up (a damaged cache file), if set.
  std::function<void(const std::string&)> warning;
};

struct Experiment {
  config::ExperimentConfig config;
  TaskSpec spec;
  std::unique_ptr<Archive> archive;
  std::unique_ptr<Emitter> emitter;
  int64_t run_id = 0;          // drawn when the run first starts, kept across resumes
  uint32_t epoch = 0;          // 0 for a fresh run, +1 per resume
  uint64_t quarantined = 0;    // candidates whose unit ran out of attempts
  uint64_t generation = 0;     // generations completed
  uint64_t evaluations = 0;    // evaluations completed (every candidate evaluated)
  uint64_t paper_evaluations = 0;  // the same, counted as the algorithm's paper counts them
  uint64_t environment_steps = 0;  // control steps of the episodes counted (budget.max_environment_steps)
  double loop_seconds = 0;     // optimisation-loop time of all epochs so far
  double setup_seconds = 0;    // this process's start-up (CVT centroids, checkpoint load)

  // Validates `config`, checks its memory estimate and builds everything (computes CVT
  // centroids). Throws ConfigError.
  static Experiment create(const config::ExperimentConfig& config, const SetupOptions& setup = {});
  // Restores a checkpoint; `overlay` (may be empty) may change the budget, scheduler and
  // output sections only. Throws ConfigError on an unreadable or inconsistent checkpoint,
  // or one this machine cannot hold.
  static Experiment resume(const checkpoint::Checkpoint& checkpoint,
                           const config::ExperimentConfig& overlay, const SetupOptions& setup = {});

  // Evaluations the next generation may still spend (0 when the budget is exhausted, by
  // evaluations, generations or environment steps).
  uint64_t remaining_evaluations() const;
  bool finished() const;
  checkpoint::Checkpoint to_checkpoint() const;
};

// Archive shape implied by the config and task (grid shape vs descriptor dimension, ...);
// CVT centroids from setup's cache when it names one. Throws ConfigError.
std::shared_ptr<const CellLocator> make_locator(const config::ExperimentConfig& config,
                                                const TaskSpec& spec, const SetupOptions& setup = {});

}  // namespace qdfleet
