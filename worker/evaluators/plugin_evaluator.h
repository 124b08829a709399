// A task plugin's evaluator (common/tasks/task_plugin.h) behind the Evaluator seam: one per
// worker thread, each with its own task and plugin evaluator. The plugin writes into
// buffers of this class that end in guard values, so a plugin that writes more results than
// its task declares (a wrong descriptor_dim), or reports impossible step counts, fails the
// unit with a message instead of handing wrong data to the master.
#pragma once

#include <vector>

#include "common/tasks/task_plugin.h"
#include "proto/config.pb.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

class PluginEvaluator final : public Evaluator {
 public:
  // Throws ConfigError as PluginTask does, or when the plugin cannot create an evaluator.
  explicit PluginEvaluator(const config::TaskConfig& task);
  ~PluginEvaluator() override;
  int genotype_dim() const override { return task_.info().genotype_dim; }
  int descriptor_dim() const override { return task_.info().descriptor_dim; }
  bool runs_episodes() const override { return task_.info().episode_length > 0; }
  // Throws std::runtime_error when the plugin reports an error or breaks its contract.
  void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness, double* descriptors,
                uint8_t* valid, int32_t* steps) override;

 private:
  PluginTask task_;
  void* evaluator_ = nullptr;
  std::vector<double> fitness_, descriptors_;
  std::vector<uint8_t> valid_;
  std::vector<int32_t> steps_;
};

}  // namespace qdfleet
