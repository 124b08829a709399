// The evaluators of external tasks (common/tasks/external_task.h): provided by the program
// that embeds the worker — the Python binding registers a Python function's — under the
// task's key, "name@version". A worker serves, and announces, every key registered before
// it is made.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

// Makes one evaluator (one per worker thread) for the spec the unit's config declares.
// The evaluator checks what the function returns against that spec and throws
// std::runtime_error when it cannot evaluate a batch (the unit fails, the master retries it).
using ExternalEvaluatorFactory = std::function<std::unique_ptr<Evaluator>(const TaskSpec& spec)>;

// Throws ConfigError when `key` is registered already or is not "name@version".
void register_external_evaluator(const std::string& key, ExternalEvaluatorFactory factory);
// Forgets `key`'s evaluator (evaluators made from it live on); nothing when it has none.
void unregister_external_evaluator(const std::string& key);
// The keys registered, in order.
std::vector<std::string> external_task_keys();

// The evaluator of config's external task. Throws ConfigError when its spec is impossible
// or nothing here evaluates its key.
std::unique_ptr<Evaluator> make_external_evaluator(const config::TaskConfig& config);

// Start-up check of a program that evaluates config's external task itself: evaluates 4
// genotypes drawn from the task's initial range, so that a function returning the wrong
// shapes or types is a ConfigError (exit code 2) before the run starts, naming the problem.
void check_external_evaluator(const config::TaskConfig& config);

}  // namespace qdfleet
