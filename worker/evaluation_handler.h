// The worker's part in evaluation (proto/lcm/eval_batch_t.lcm): a work unit's genotypes
// rebuilt from its recipes (common/wire/work_unit.h) and its parents, evaluated by the
// task's evaluator, and the answer: a result and, for a unit that asks for them, its
// trajectories. Thread-safe: each pool thread evaluates with its own EvaluatorSlot.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/wire/work_unit.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "worker/parent_handler.h"

namespace qdfleet {

class Evaluator;

// A thread's evaluator, kept from unit to unit while the task stays the same.
struct EvaluatorSlot {
  std::string task;  // the encoded TaskConfig it evaluates
  std::unique_ptr<Evaluator> evaluator;
};

struct EvaluationAnswer {
  EvaluationAnswer(const qdwire::eval_batch_t& unit, const std::string& worker_id) : result(unit, worker_id) {}
  WorkResult result;                              // OK, or why it failed
  std::vector<qdwire::trajectory_chunk_t> chunks;  // to publish before the result
  bool late = false;  // its generation is complete (LateUnit): no answer at all
};

class EvaluationHandler {
 public:
  struct Options {
    bool null_evaluator = false;  // WorkerOptions' namesakes
    bool null_recipes = false;
    bool cuda = false;
  };
  EvaluationHandler(Options options, ParentHandler& parents) : options_(options), parents_(parents) {}
  // Every task it can evaluate (task_key), as heartbeats announce them: the table's and the
  // external tasks' (plugins loaded, external evaluators registered), or with `cuda` those
  // with a kernel.
  static std::vector<std::string> served_tasks(bool cuda);

  // The answer of `worker_id` to a well-formed unit, evaluated on the calling thread with
  // `slot`'s evaluator (rebuilt when the unit's task differs from the slot's).
  EvaluationAnswer evaluate(const qdwire::eval_batch_t& unit, const std::string& worker_id, EvaluatorSlot& slot);

  int64_t evaluations_done() const { return evaluations_done_; }
  int64_t late_units() const { return late_units_; }
  // Thread-seconds rebuilding genotypes (bases, noise, parents) and in the task's evaluator.
  double variation_seconds() const { return static_cast<double>(variation_us_) * 1e-6; }
  double evaluation_seconds() const { return static_cast<double>(evaluation_us_) * 1e-6; }

 private:
  const Options options_;
  ParentHandler& parents_;
  std::atomic<int64_t> evaluations_done_{0}, late_units_{0};
  std::atomic<int64_t> variation_us_{0}, evaluation_us_{0};
};

}  // namespace qdfleet
