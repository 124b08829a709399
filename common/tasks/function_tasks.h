// The benchmark functions of the QD literature (no physics, any dimension n): one table,
// read by the master's spec (function_task_spec) and the worker's evaluator
// (worker/evaluators/function_evaluator.h), so both sides compute the same thing.
//
//   sphere, rastrigin: the linear-projection benchmarks of CMA-ME (Fontaine et al. 2020) and
//     CMA-MAE (Fontaine & Nikolaidis 2023), as pyribs' tutorials define them: the optimum
//     shifted to x_i = 0.4 * 5.12, the fitness normalised so that 100 is the optimum and 0
//     the worst point of [-5.12, 5.12]^n, and the descriptor the sums of the two halves of
//     the genotype, each gene clipped as x outside [-5.12, 5.12] becomes 5.12 / x; the
//     descriptor box [-5.12 n/2, 5.12 n/2]^2. Genotypes are not bounded; the initial ones are
//     drawn in [-5.12, 5.12]^n. QD offset 0 (pyribs').
//   sphere_qdax, rastrigin_qdax: QDax's standard_functions: genes p in [0, 1]^n (clipped)
//     read as x = 10 p - 5, fitness -sum x^2 and -(10 n + sum x^2 - 10 cos(2 pi x)), the
//     descriptor (p_1, p_2) in [0, 1]^2; QD offsets 25 n and 40.36 n, the worst of the box.
//   rastrigin_proj_qdax: QDax's rastrigin_proj: the shifted Rastrigin above, negated, not
//     normalised, with the means of the clipped halves as descriptor, in [-5.12, 5.12]^2;
//     QD offset 62.47 n (the worst of [-5.12, 5.12]^n).
#pragma once

#include <string>
#include <vector>

#include "common/tasks/function_math.h"
#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"

namespace qdfleet {

struct FunctionTaskInfo {
  std::string name;
  int descriptor_dim = 2;
  // Fitness of the n genes x (larger is better); writes descriptor_dim values.
  double (*evaluate)(const float* x, int n, double* descriptor) = nullptr;
  // The spec of an n-gene instance (bounds, initial box, descriptor box, offset).
  void (*shape)(int n, TaskSpec& spec) = nullptr;
  function_math::Function id = function_math::Function::kSphere;  // its arithmetic (function_math.h)
};

const std::vector<FunctionTaskInfo>& function_tasks();
// Null when `name` is not a benchmark function.
const FunctionTaskInfo* find_function_task(const std::string& name);

// Throws ConfigError on dimensions outside [2, 1000000] or another task family's options.
TaskSpec function_task_spec(const config::TaskConfig& config);

}  // namespace qdfleet
