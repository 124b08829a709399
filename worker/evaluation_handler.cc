#include "worker/evaluation_handler.h"

#include <algorithm>
#include <chrono>
#include <exception>

#include "common/config_error.h"
#include "common/tasks/task_spec.h"
#include "common/tasks/task_table.h"
#include "proto/config.pb.h"
#include "qdwire/eval_result_t.hpp"
#include "worker/evaluators/cuda_evaluator.h"
#include "worker/evaluators/evaluator_registry.h"
#include "worker/evaluators/external_evaluator.h"
#include "worker/evaluators/null_evaluator.h"

namespace qdfleet {

std::vector<std::string> EvaluationHandler::served_tasks(bool cuda) {
  std::vector<std::string> keys;
  for (const TaskRow& row : task_table()) {
    config::TaskConfig task;
    task.set_name(row.name);
    if (!cuda || cuda_kernel_missing(task).empty()) keys.push_back(task_key(row));
  }
  if (!cuda)
    for (const std::string& key : external_task_keys()) keys.push_back(key);
  return keys;
}

EvaluationAnswer EvaluationHandler::evaluate(const qdwire::eval_batch_t& unit, const std::string& worker_id,
                                             EvaluatorSlot& slot) {
  EvaluationAnswer out(unit, worker_id);
  WorkResult& answer = out.result;
  qdwire::eval_result_t& result = answer.message();
  std::vector<qdwire::trajectory_chunk_t>& chunks = out.chunks;
  std::string& last_task = slot.task;
  std::unique_ptr<Evaluator>& evaluator = slot.evaluator;
  try {
    // The task travels with every unit; rebuild the evaluator only when it changes.
    std::string task_bytes(unit.task_config.begin(), unit.task_config.end());
    if (!evaluator || task_bytes != last_task) {
      config::TaskConfig task;
      if (!task.ParseFromString(task_bytes)) throw ConfigError("undecodable task config");
      evaluator = options_.null_evaluator ? make_null_evaluator(task)
                  : options_.cuda         ? make_cuda_evaluator(task)
                                          : make_evaluator(task);
      last_task = task_bytes;
    }
    if (unit.genotype_dim != evaluator->genotype_dim())
      throw ConfigError("genotype_dim " + std::to_string(unit.genotype_dim) + " != task's " +
                        std::to_string(evaluator->genotype_dim()));
    const int n = unit.count;
    const int dd = evaluator->descriptor_dim();
    answer.resize(n, dd);
    const bool record = unit.trajectory_chunk_rows > 0;
    const TrajectoryShape shape = evaluator->trajectory_shape();
    if (record && shape.empty()) {
      config::TaskConfig task;
      task.ParseFromString(last_task);
      throw ConfigError("the unit asks for trajectories and task '" + task.name() +
                        "' is not a Markov decision process");
    }
    std::vector<float> rows;
    // Step counts go back for every unit of a task with episodes (the master's budget).
    const bool counted = record || evaluator->runs_episodes();
    std::vector<int32_t> steps(counted ? n : 0);
    std::vector<uint8_t> terminated(record ? n : 0);
    // Isoline children (and parents rebuilt from recipes) are clipped to the task's bounds,
    // the master's exactly.
    struct Bounds {
      std::string task;
      std::vector<float> lower, upper;
    };
    thread_local Bounds bounds;
    if ((has_isoline_children(unit) || unit.n_parent_refs > 0) && bounds.task != last_task) {
      config::TaskConfig task;
      task.ParseFromString(last_task);
      const TaskSpec spec = make_task_spec(task);
      bounds.lower.assign(spec.genotype_lower.data(), spec.genotype_lower.data() + spec.genotype_lower.size());
      bounds.upper.assign(spec.genotype_upper.data(), spec.genotype_upper.data() + spec.genotype_upper.size());
      bounds.task = last_task;
      parents_.set_bounds(bounds.lower, bounds.upper);
    }
    auto lap = std::chrono::steady_clock::now();
    // The time since the last lap, to `total` (variation or evaluation).
    auto count_lap = [&lap](std::atomic<int64_t>& total) {
      const auto now = std::chrono::steady_clock::now();
      total += std::chrono::duration_cast<std::chrono::microseconds>(now - lap).count();
      lap = now;
    };
    const auto* null = options_.null_recipes ? dynamic_cast<const NullEvaluator*>(evaluator.get()) : nullptr;
    if (null != nullptr) {
      // The master's capacity alone: each candidate's pseudo-result from its recipe, nothing
      // rebuilt and no parent needed.
      const std::vector<uint64_t> digests = base_digests(unit);
      std::vector<uint64_t> identities(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) identities[i] = recipe_identity(unit, digests, i);
      null->evaluate_identities(identities.data(), n, result.fitness.data(), result.descriptors.data(),
                                reinterpret_cast<uint8_t*>(result.valid.data()), counted ? steps.data() : nullptr);
      count_lap(evaluation_us_);
    } else {
      const std::vector<ParentCache::Genotype> held =
          unit.n_parent_refs > 0 ? parents_.of_unit(unit, bounds.lower.data(), bounds.upper.data())
                                 : std::vector<ParentCache::Genotype>{};
      std::vector<const float*> parents;
      for (const ParentCache::Genotype& p : held) parents.push_back(p->data());
      // Rebuild the genotypes (bases plus ES noise) a chunk at a time, so a unit of many ES
      // samples of a large policy never needs all of them in memory at once.
      const size_t g = static_cast<size_t>(unit.genotype_dim);
      const int chunk = static_cast<int>(std::max<size_t>(1, (size_t{4} << 20) / std::max<size_t>(1, 4 * g)));
      std::vector<float> genotypes(static_cast<size_t>(std::min(n, chunk)) * g);
      for (int first = 0; first < n; first += chunk) {
        const int m = std::min(chunk, n - first);
        rebuild_genotypes(unit, first, m, genotypes.data(), parents, bounds.lower.data(), bounds.upper.data());
        count_lap(variation_us_);
        double* fitness = result.fitness.data() + first;
        double* descriptors = result.descriptors.data() + static_cast<size_t>(first) * dd;
        uint8_t* valid = reinterpret_cast<uint8_t*>(result.valid.data()) + first;
        if (record)
          evaluator->evaluate_recording(genotypes.data(), m, unit.episode_seeds.data() + first,
                                        unit.n_exploration > 0 ? unit.exploration.data() + first : nullptr, fitness,
                                        descriptors, valid, rows, steps.data() + first,
                                        terminated.data() + first);
        else
          evaluator->evaluate(genotypes.data(), m, unit.episode_seeds.data() + first, fitness,
                              descriptors, valid, counted ? steps.data() + first : nullptr);
        count_lap(evaluation_us_);
      }
    }
    // A candidate whose fitness or descriptor is not finite is invalid, whatever the task
    // said: the master refuses a result claiming a valid non-finite value (a forgery).
    const int width = shape.row_width();
    size_t row = 0;  // start of candidate i's rows in the stream
    for (int i = 0; i < n; ++i) {
      const size_t own = record && steps[i] > 0 ? static_cast<size_t>(steps[i] + 1) * width : 0;
      if (result.valid[i] && !evaluation_finite(result, i)) {
        result.valid[i] = 0;
        result.fitness[i] = 0;
        for (int k = 0; k < dd; ++k) result.descriptors[i * dd + k] = 0;
        if (counted) steps[i] = 0;
        if (record) {  // and its trajectory goes too
          rows.erase(rows.begin() + static_cast<std::ptrdiff_t>(row),
                     rows.begin() + static_cast<std::ptrdiff_t>(row + own));
          terminated[i] = 0;
          continue;
        }
      }
      row += own;
    }
    if (record)
      chunks = make_trajectory_chunks(result, steps, terminated, shape, rows, unit.trajectory_chunk_rows);
    else if (counted)
      set_steps(result, steps);
    evaluations_done_ += n;
  } catch (const LateUnit&) {
    ++late_units_;
    out.late = true;
  } catch (const std::exception& e) {
    answer.fail(dynamic_cast<const ConfigError*>(&e) != nullptr, e.what());
    chunks.clear();
  }
  return out;
}

}  // namespace qdfleet
