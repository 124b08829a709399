// What a task costs through the plugin path: the example plugin
// (deploy/examples/task_plugin) evaluated by its own evaluate() called directly, and through
// PluginEvaluator, which adds the guard values and the copies out of its buffers. Items are
// candidates; Args are (candidates per call, genes).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "common/rng.h"
#include "common/tasks/task_plugin.h"
#include "worker/evaluators/evaluator_registry.h"

namespace qdfleet {
namespace {

const std::string kExample = QD_BINARY_DIR "/libexample_rastrigin.so";

config::TaskConfig example_task(int genes) {
  load_task_plugin(kExample);
  config::TaskConfig c;
  c.set_name("example_rastrigin");
  c.mutable_plugin()->set_parameters("dimensions=" + std::to_string(genes));
  return c;
}

std::vector<float> genotypes(int count, int genes) {
  Rng rng(7);
  std::vector<float> g(static_cast<size_t>(count) * genes);
  for (float& x : g) x = static_cast<float>(rng.uniform() * 10.24 - 5.12);
  return g;
}

struct Outputs {
  explicit Outputs(int n) : seeds(n), fitness(n), descriptors(2 * n), valid(n) {
    for (int i = 0; i < n; ++i) seeds[i] = i;
  }
  std::vector<int64_t> seeds;
  std::vector<double> fitness, descriptors;
  std::vector<uint8_t> valid;
};

void BM_PluginDirect(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), genes = static_cast<int>(state.range(1));
  const PluginTask task(example_task(genes));
  char error[256] = {};
  void* evaluator = task.api().create_evaluator(task.handle(), error, sizeof error);
  const std::vector<float> g = genotypes(n, genes);
  Outputs out(n);
  for (auto _ : state) {
    task.api().evaluate(evaluator, g.data(), n, out.seeds.data(), out.fitness.data(), out.descriptors.data(),
                        out.valid.data(), nullptr, error, sizeof error);
    benchmark::DoNotOptimize(out.fitness.data());
  }
  task.api().destroy_evaluator(evaluator);
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_PluginDirect)->Args({1, 10})->Args({100, 10})->Args({100, 100})->Args({1024, 100});

void BM_PluginEvaluator(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), genes = static_cast<int>(state.range(1));
  const std::unique_ptr<Evaluator> e = make_evaluator(example_task(genes));
  const std::vector<float> g = genotypes(n, genes);
  Outputs out(n);
  for (auto _ : state) {
    e->evaluate(g.data(), n, out.seeds.data(), out.fitness.data(), out.descriptors.data(), out.valid.data(), nullptr);
    benchmark::DoNotOptimize(out.fitness.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_PluginEvaluator)->Args({1, 10})->Args({100, 10})->Args({100, 100})->Args({1024, 100});

}  // namespace
}  // namespace qdfleet
