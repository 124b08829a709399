// The deep-RL learners' step costs at the papers' sizes, one core: a TD3 training step
// (critic update, and the greedy actor's every second step), a SAC training step, and a policy-gradient step of a
// PGA-ME offspring (Td3::improve_policy), on batches of 256 transitions from a full buffer.
// Arguments: observation size, action size, policy hidden width (critics are 256-256).
//   Ant (ant_uni, anttrap: 27 / 29 obs, 8 actions), Walker2d (17, 6), Humanoid (45, 17);
//   policies 64-64 (MEMES, Lim et al.) and 256-256 (PBT-ME).
// And QD-PG's state archive: the novelty rewards of one training batch (256 states) and one
// generation's insertion (100 walks of 250 steps), against an archive of QDax's 10,000
// positions (the final-position tasks' (x, y) state descriptors; a feet-contact task holds
// at most 2^feet distinct ones).
#include <benchmark/benchmark.h>

#include "common/memory_tuning.h"
#include "common/rng.h"
#include "common/learning/sac.h"
#include "master/emitters/state_archive.h"
#include "common/learning/td3.h"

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

// A SAC training step of PBT-ME's agents (256-256 policy and critics): temperature, critics
// and policy; the same arguments.
void BM_SacTrainingStep(benchmark::State& state) {
  keep_large_buffers_in_the_heap();
  const int obs = static_cast<int>(state.range(0)), act = static_cast<int>(state.range(1));
  const ReplayBuffer buffer = filled_buffer(obs, act);
  SacSettings s;
  s.policy_hidden = {static_cast<int>(state.range(2)), static_cast<int>(state.range(2))};
  Sac sac(obs, act, s, 1);
  uint64_t step = 0;
  for (auto _ : state) sac.train_step(buffer, derive_key(2, step++));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SacTrainingStep)->Args({27, 8, 256})->Args({17, 6, 256})->Args({45, 17, 256})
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

// An archive of 10,000 positions spread over a 60 m square (0.1 apart at the least).
StateArchive full_state_archive() {
  StateArchive a(2, StateArchiveSettings{});
  Eigen::MatrixXf xy(2, 10000);
  for (int j = 0; j < 10000; ++j) xy.col(j) << -30.0f + 0.6f * static_cast<float>(j % 100), -30.0f + 0.6f * static_cast<float>(j / 100);
  a.insert(xy);
  return a;
}

Eigen::MatrixXf random_positions(int n, uint64_t key) {
  Rng rng(key);
  return Eigen::MatrixXf::NullaryExpr(2, n, [&] { return static_cast<float>(60 * rng.uniform() - 30); });
}

void BM_StateNoveltyOfABatch(benchmark::State& state) {
  const StateArchive archive = full_state_archive();
  const Eigen::MatrixXf batch = random_positions(256, 1);
  for (auto _ : state) benchmark::DoNotOptimize(archive.novelty(batch));
  state.SetItemsProcessed(256 * state.iterations());
}
BENCHMARK(BM_StateNoveltyOfABatch)->Unit(benchmark::kMillisecond);

// One generation's root positions: 100 walks of 250 steps from random starts, a step of at
// most 5 cm along each axis (an Ant at 1 m/s, 0.05 s a step).
Eigen::MatrixXf walks(uint64_t key) {
  Rng rng(key);
  Eigen::MatrixXf xy(2, 100 * 250);
  for (int e = 0; e < 100; ++e) {
    float x = static_cast<float>(20 * rng.uniform() - 10), y = static_cast<float>(20 * rng.uniform() - 10);
    for (int t = 0; t < 250; ++t) {
      x += static_cast<float>(0.1 * rng.uniform() - 0.05);
      y += static_cast<float>(0.1 * rng.uniform() - 0.05);
      xy(0, e * 250 + t) = x;
      xy(1, e * 250 + t) = y;
    }
  }
  return xy;
}

void BM_StateArchiveInsertionOfAGeneration(benchmark::State& state) {
  const StateArchive full = full_state_archive();
  const Eigen::MatrixXf generation = walks(2);
  for (auto _ : state) {
    StateArchive a = full;
    a.insert(generation);
    benchmark::DoNotOptimize(a.size());
  }
  state.SetItemsProcessed(100 * 250 * state.iterations());
}
BENCHMARK(BM_StateArchiveInsertionOfAGeneration)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace qdfleet
