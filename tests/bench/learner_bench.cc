// The deep-RL learners' step costs at the papers' sizes, one core: a TD3 training step
// (critic update, and the greedy actor's every second step) and a policy-gradient step of a
// PGA-ME offspring (Td3::improve_policy), on batches of 256 transitions from a full buffer.
// Arguments: observation size, action size, policy hidden width (critics are 256-256).
//   Ant (ant_uni, anttrap: 27 / 29 obs, 8 actions), Walker2d (17, 6), Humanoid (45, 17);
//   policies 64-64 (MEMES, Lim et al.) and 256-256 (PBT-ME).
#include <benchmark/benchmark.h>

#include "common/memory_tuning.h"
#include "common/rng.h"
#include "master/learning/td3.h"

namespace qdfleet {
namespace {

ReplayBuffer filled_buffer(int obs_dim, int action_dim) {
  ReplayBuffer buffer(20000, obs_dim, action_dim);
  for (int e = 0; e < 100; ++e) {
    Trajectory t;
    t.obs = Eigen::MatrixXf::Random(obs_dim, 201);
    t.actions = Eigen::MatrixXf::Random(action_dim, 200);
    t.rewards = Eigen::VectorXf::Random(200);
    buffer.add(t);
  }
  return buffer;
}

Td3Settings settings(int policy_width) {
  Td3Settings s;
  s.policy_hidden = {policy_width, policy_width};
  return s;
}

void BM_Td3TrainingStep(benchmark::State& state) {
  keep_large_buffers_in_the_heap();
  const int obs = static_cast<int>(state.range(0)), act = static_cast<int>(state.range(1));
  const ReplayBuffer buffer = filled_buffer(obs, act);
  Td3 td3(obs, act, settings(static_cast<int>(state.range(2))), 1);
  uint64_t step = 0;
  for (auto _ : state) td3.train_step(buffer, derive_key(2, step++));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Td3TrainingStep)->Args({27, 8, 64})->Args({17, 6, 64})->Args({27, 8, 256})->Args({45, 17, 256})
    ->Unit(benchmark::kMillisecond);

void BM_PolicyGradientStep(benchmark::State& state) {
  keep_large_buffers_in_the_heap();
  const int obs = static_cast<int>(state.range(0)), act = static_cast<int>(state.range(1));
  const ReplayBuffer buffer = filled_buffer(obs, act);
  Td3 td3(obs, act, settings(static_cast<int>(state.range(2))), 1);
  const Eigen::VectorXf policy = td3.greedy_policy();
  uint64_t key = 0;
  // Ten steps a call, as one offspring's first ten of its hundred.
  for (auto _ : state) benchmark::DoNotOptimize(td3.improve_policy(policy, 10, 1e-3, buffer, key++));
  state.SetItemsProcessed(10 * state.iterations());
}
BENCHMARK(BM_PolicyGradientStep)->Args({27, 8, 64})->Args({17, 6, 64})->Args({27, 8, 256})->Args({45, 17, 256})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace qdfleet
