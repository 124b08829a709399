#include "worker/evaluators/external_evaluator.h"

#include <algorithm>
#include <mutex>

#include "common/config_error.h"
#include "common/rng.h"
#include "common/tasks/task_table.h"

namespace qdfleet {

namespace {

// The factories by key, in the order registered (the order workers announce them).
struct Registry {
  std::mutex mutex;
  std::vector<std::pair<std::string, ExternalEvaluatorFactory>> factories;
  auto find(const std::string& key) {
    return std::find_if(factories.begin(), factories.end(), [&](const auto& f) { return f.first == key; });
  }
};

Registry& registry() {
  static Registry r;
  return r;
}

// The evaluator of config's task, whose spec is `spec`.
std::unique_ptr<Evaluator> evaluator_for(const config::TaskConfig& config, const TaskSpec& spec) {
  const std::string key = task_key(config);
  ExternalEvaluatorFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto it = r.find(key);
    if (it == r.factories.end())
      throw ConfigError("task '" + key + "' is external: it is evaluated by the programs that serve it "
                        "(qdfleet.serve in Python), and this one does not");
    factory = it->second;
  }
  std::unique_ptr<Evaluator> evaluator = factory(spec);
  if (evaluator == nullptr) throw ConfigError("task '" + key + "': its evaluator could not be made");
  return evaluator;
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
  if (r.find(key) != r.factories.end()) throw ConfigError("external task '" + key + "' has an evaluator already");
  r.factories.emplace_back(key, std::move(factory));
}

void unregister_external_evaluator(const std::string& key) {
  ExternalEvaluatorFactory dropped;  // released outside the lock: it may hold a Python object
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.find(key);
  if (it == r.factories.end()) return;
  dropped = std::move(it->second);
  r.factories.erase(it);
}

std::vector<std::string> external_task_keys() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> keys;
  for (const auto& f : r.factories) keys.push_back(f.first);
  return keys;
}

std::unique_ptr<Evaluator> make_external_evaluator(const config::TaskConfig& config) {
  return evaluator_for(config, make_task_spec(config));
}

void check_external_evaluator(const config::TaskConfig& config) {
  const TaskSpec spec = make_task_spec(config);
  std::unique_ptr<Evaluator> evaluator = evaluator_for(config, spec);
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
