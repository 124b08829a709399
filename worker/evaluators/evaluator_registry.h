// The worker's evaluator registry: the evaluator of a task comes from its family in the
// task table (common/tasks/task_table.h), the same table the master's specs come from.
#pragma once

#include <memory>

#include "proto/config.pb.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

// Builds the evaluator for config.name() after the same checks as the master's
// (make_task_spec): the task config arrives over the network. Throws ConfigError for an
// unknown task or bad parameters.
std::unique_ptr<Evaluator> make_evaluator(const config::TaskConfig& config);

// The NullEvaluator (null_evaluator.h) with the shapes of config's task, after the same
// checks: for benchmarks and tests of everything but the evaluation.
std::unique_ptr<Evaluator> make_null_evaluator(const config::TaskConfig& config);

}  // namespace qdfleet
