#include "worker/evaluators/external_evaluator.h"

#include <algorithm>
#include <map>
#include <mutex>

#include "common/config_error.h"
#include "common/rng.h"
#include "common/tasks/task_table.h"

namespace qdfleet {

namespace {

struct Registry {
  std::mutex mutex;
  std::vector<std::string> keys;
  std::map<std::string, ExternalEvaluatorFactory> factories;
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

void register_external_evaluator(const std::string& key, ExternalEvaluatorFactory factory) {
  const size_t at = key.find('@');
  if (at == 0 || at == std::string::npos || at + 1 == key.size() || key.find('@', at + 1) != std::string::npos)
    throw ConfigError("external task '" + key + "': the key of an external task is \"name@version\"");
  if (lookup_task(key.substr(0, at)) != nullptr)
    throw ConfigError("external task '" + key + "': '" + key.substr(0, at) +
                      "' is a built-in or plugin task; an external task needs a name of its own");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  if (r.factories.count(key) > 0) throw ConfigError("external task '" + key + "' has an evaluator already");
  r.keys.push_back(key);
  r.factories[key] = std::move(factory);
}

void unregister_external_evaluator(const std::string& key) {
  ExternalEvaluatorFactory dropped;  // released outside the lock: it may hold a Python object
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.factories.find(key);
  if (it == r.factories.end()) return;
  dropped = std::move(it->second);
  r.factories.erase(it);
  r.keys.erase(std::find(r.keys.begin(), r.keys.end(), key));
}

std::vector<std::string> external_task_keys() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.keys;
}

std::unique_ptr<Evaluator> make_external_evaluator(const config::TaskConfig& config) {
  const TaskSpec spec = make_task_spec(config);
  const std::string key = task_key(config);
  ExternalEvaluatorFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto it = r.factories.find(key);
    if (it == r.factories.end())
      throw ConfigError("task '" + key + "' is external: it is evaluated by the programs that serve it "
                        "(qdfleet.serve in Python), and this one does not");
    factory = it->second;
  }
  std::unique_ptr<Evaluator> evaluator = factory(spec);
  if (evaluator == nullptr) throw ConfigError("task '" + key + "': its evaluator could not be made");
  return evaluator;
}

void check_external_evaluator(const config::TaskConfig& config) {
  std::unique_ptr<Evaluator> evaluator = make_external_evaluator(config);
  const TaskSpec spec = make_task_spec(config);
  constexpr int kCount = 4;
  const int g = spec.genotype_dim, d = spec.descriptor_dim;
  std::vector<float> genotypes(static_cast<size_t>(kCount) * g);
  Rng rng(0x5eed'c0de);
  for (int i = 0; i < kCount; ++i)
    for (int j = 0; j < g; ++j)
      genotypes[static_cast<size_t>(i) * g + j] = static_cast<float>(
          spec.init_lower[j] + rng.uniform() * (static_cast<double>(spec.init_upper[j]) - spec.init_lower[j]));
  std::vector<int64_t> seeds(kCount);
  for (int i = 0; i < kCount; ++i) seeds[i] = static_cast<int64_t>(rng.next_u64() >> 1);
  std::vector<double> fitness(kCount), descriptors(static_cast<size_t>(kCount) * d);
  std::vector<uint8_t> valid(kCount);
  std::vector<int32_t> steps(kCount);
  try {
    evaluator->evaluate(genotypes.data(), kCount, seeds.data(), fitness.data(), descriptors.data(), valid.data(),
                        steps.data());
  } catch (const std::runtime_error& e) {
    throw ConfigError("task '" + task_key(config) + "': the evaluation fails on " + std::to_string(kCount) +
                      " genotypes from its initial range: " + e.what());
  }
}

}  // namespace qdfleet
