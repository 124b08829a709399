// What the master needs to know about a task: genotype and descriptor shapes and bounds,
// and the QD-score offset. Workers own the evaluation code (worker/evaluators/evaluator.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "proto/config.pb.h"

namespace qdfleet {

struct TaskSpec {
  std::string name;
  int genotype_dim = 0;
  Eigen::VectorXf genotype_lower;  // genotypes are clipped to [lower, upper] (+-inf: never)
  Eigen::VectorXf genotype_upper;
  Eigen::VectorXf init_lower;      // initial genotypes are uniform in [init_lower, init_upper]
  Eigen::VectorXf init_upper;
  int descriptor_dim = 0;
  Eigen::VectorXd descriptor_lower;
  Eigen::VectorXd descriptor_upper;
  double qd_offset = 0;  // makes every fitness non-negative in the QD score
};

// Builds the spec of config.name() from its row of the task table (task_table.h), with
// config.qd_offset() when set. Throws ConfigError for an unknown task or bad parameters.
TaskSpec make_task_spec(const config::TaskConfig& config);

}  // namespace qdfleet
