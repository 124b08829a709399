// A worker's replica of the learners (worker/learner_replica.h), filled from the chunks the
// master publishes (common/wire/variation_unit.h): it must hold what the master's replay
// buffer holds, say exactly what it lacks, and give the policy-gradient children of the
// master's Td3 bit for bit; the checks of variation units and results; a worker declining
// what it cannot replicate.
#include "worker/learner_replica.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <boost/asio/steady_timer.hpp>

#include "common/learning/policy_improvement.h"
#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "common/wire/transport.h"
#include "common/wire/variation_unit.h"
#include "common/learning/replay_buffer.h"
#include "common/learning/td3.h"
#include "proto/config.pb.h"
#include "worker/worker.h"

namespace qdfleet {
namespace {

constexpr int kObs = 5, kAct = 2;

Trajectory random_walk(int steps, Rng& rng) {
  Trajectory t;
  t.obs.resize(kObs, steps + 1);
  t.actions.resize(kAct, steps);
  t.rewards.resize(steps);
  for (int i = 0; i < t.obs.size(); ++i) t.obs.data()[i] = static_cast<float>(rng.uniform() * 2 - 1);
  for (int i = 0; i < t.actions.size(); ++i) t.actions.data()[i] = static_cast<float>(rng.uniform() * 2 - 1);
  for (int i = 0; i < steps; ++i) t.rewards[i] = static_cast<float>(rng.uniform());
  return t;
}

std::vector<qdwire::learner_chunk_t> observations(const ReplayBuffer& b, int64_t first, int64_t count, int max_bytes = 256) {
  return observation_chunks(7, 0, 3, b.capacity(), b.obs_dim(), first, count,
                            [&b](int64_t i) { return b.observation(i % b.capacity()); }, max_bytes);
}

void add_all(LearnerReplica& r, const std::vector<qdwire::learner_chunk_t>& chunks) {
  for (const auto& c : chunks) ASSERT_EQ(r.add(c), "");
}

TEST(LearnerReplica, HoldsTheBuffersObservationsAcrossTheRingsWrapAndSaysWhatItLacks) {
  Rng rng(1);
  ReplayBuffer buffer(100, kObs, kAct);
  LearnerReplica replica;
  int64_t published = 0;
  for (int generation = 0; generation < 6; ++generation) {
    for (int e = 0; e < 3; ++e) buffer.add(random_walk(13, rng));
    std::vector<qdwire::learner_chunk_t> chunks = observations(buffer, published, buffer.added() - published);
    // Out of order, as a network may deliver them.
    std::reverse(chunks.begin(), chunks.end());
    add_all(replica, chunks);
    published = buffer.added();
  }
  ASSERT_GT(buffer.added(), buffer.capacity());  // the ring wrapped
  EXPECT_TRUE(replica.missing(7, 3, {}, buffer.added(), buffer.capacity(), 16).empty());
  for (int64_t slot = 0; slot < buffer.size(); ++slot)
    EXPECT_TRUE(std::equal(replica.observation(slot), replica.observation(slot) + kObs, buffer.observation(slot)))
        << "slot " << slot;
  // The next generation's chunks, one lost: exactly its transitions are missing.
  for (int e = 0; e < 3; ++e) buffer.add(random_walk(13, rng));
  std::vector<qdwire::learner_chunk_t> next = observations(buffer, published, buffer.added() - published);
  ASSERT_GE(next.size(), 3u);
  const qdwire::learner_chunk_t lost = next[1];
  next.erase(next.begin() + 1);
  add_all(replica, next);
  const LearnerReplica::Missing m = replica.missing(7, 3, {}, buffer.added(), buffer.capacity(), 16);
  ASSERT_EQ(m.observations.size(), 1u);
  EXPECT_EQ(m.observations[0].first, lost.first);
  EXPECT_EQ(m.observations[0].second, lost.n_values / kObs);
  // A late copy of an older chunk overwrites nothing newer.
  add_all(replica, observations(buffer, 0, 40));
  EXPECT_EQ(replica.missing(7, 3, {}, buffer.added(), buffer.capacity(), 16).observations.size(), 1u);
  add_all(replica, {lost});
  EXPECT_TRUE(replica.missing(7, 3, {}, buffer.added(), buffer.capacity(), 16).empty());
  // Another run, or a buffer of another capacity: everything is missing.
  EXPECT_EQ(replica.missing(8, 3, {}, buffer.added(), buffer.capacity(), 16).observations.size(), 1u);
  EXPECT_EQ(replica.missing(7, 3, {}, buffer.added(), 50, 16).observations.size(), 1u);
}

TEST(LearnerReplica, ACriticIsWholeOnlyWithEveryChunkOfItsGeneration) {
  Eigen::VectorXf critic = Eigen::VectorXf::LinSpaced(1000, -1, 1);
  const auto chunks = critic_chunks(7, 0, 4, 1, critic.data(), critic.size(), 1024);
  ASSERT_GE(chunks.size(), 4u);
  LearnerReplica r;
  for (size_t i = 1; i < chunks.size(); ++i) ASSERT_EQ(r.add(chunks[i]), "");
  EXPECT_EQ(r.missing(7, 4, {1}, 1, 1, 16).critics, std::vector<int>{1});
  ASSERT_EQ(r.add(chunks[0]), "");
  EXPECT_TRUE(r.missing(7, 4, {1}, 0, 1, 16).empty());
  EXPECT_TRUE(std::equal(r.critic(1), r.critic(1) + 1000, critic.data()));
  EXPECT_EQ(r.missing(7, 5, {1}, 0, 1, 16).critics, std::vector<int>{1}) << "a critic of another generation";
  EXPECT_EQ(r.missing(7, 4, {0, 1}, 0, 1, 16).critics, std::vector<int>{0});
  // Refused, and nothing changed: non-finite values, out of range.
  qdwire::learner_chunk_t bad = chunks[0];
  bad.values[3] = NAN;
  EXPECT_NE(r.add(bad), "");
  bad = chunks[0];
  bad.first = 990;
  EXPECT_NE(r.add(bad), "");
  bad = chunks[0];
  bad.learner = 9;
  EXPECT_NE(r.add(bad), "");
  bad = chunks[0];
  bad.kind = 7;
  EXPECT_NE(r.add(bad), "");
  qdwire::learner_chunk_t huge{};
  huge.run_id = 7;
  huge.kind = qdwire::learner_chunk_t::KIND_OBSERVATIONS;
  huge.total = int64_t{1} << 40;
  huge.width = 1;
  huge.values = {1.0f};
  huge.n_values = 1;
  EXPECT_NE(r.add(huge), "") << "a buffer too large to replicate";
  EXPECT_TRUE(r.missing(7, 4, {1}, 0, 1, 16).empty());
}

TEST(LearnerReplica, ChildrenFromTheReplicaAreTheMastersBitForBit) {
  Rng rng(2);
  ReplayBuffer buffer(300, kObs, kAct);
  for (int e = 0; e < 40; ++e) buffer.add(random_walk(11, rng));  // wraps
  Td3Settings s;
  s.policy_hidden = {8};
  s.critic_hidden = {16, 16};
  s.batch_size = 32;
  Td3 td3(kObs, kAct, s, 3);
  for (int k = 0; k < 20; ++k) td3.train_step(buffer, derive_key(4, k));
  LearnerReplica replica;
  add_all(replica, observations(buffer, 0, buffer.added(), 4096));
  add_all(replica, critic_chunks(7, 0, 3, 0, td3.critic1().data(), td3.critic1().size(), 4096));
  ASSERT_TRUE(replica.missing(7, 3, {0}, buffer.added(), buffer.capacity(), 16).empty());
  PolicyImprovement p = td3.policy_improvement(25, 1e-3, buffer);
  p.critic = replica.critic(0);
  p.observation = [&replica](int64_t slot) { return replica.observation(slot); };
  Eigen::VectorXf parent(td3.policy_net().parameter_count());
  for (int i = 0; i < parent.size(); ++i) parent[i] = static_cast<float>(rng.uniform() - 0.5);
  for (uint64_t key : {11u, 12u, 13u}) {
    const Eigen::VectorXf master = td3.improve_policy(parent, 25, 1e-3, buffer, key);
    const Eigen::VectorXf worker = improve_policy(p, parent, key);
    EXPECT_NE((master - parent).norm(), 0.0f);
    EXPECT_EQ(0, std::memcmp(master.data(), worker.data(), sizeof(float) * master.size())) << "key " << key;
  }
}

qdwire::variation_unit_t unit() {
  qdwire::variation_unit_t u{};
  u.run_id = 1;
  u.unit_id = 1;
  u.steps = 2;
  u.learning_rate = 1e-3;
  u.batch_size = 8;
  u.buffer_added = 10;
  u.buffer_capacity = 100;
  u.genotype_dim = 3;
  u.count = 2;
  u.learner = {0, 1};
  u.key = {1, 2};
  u.parents.assign(6, 0.5f);
  u.n_parent_values = 6;
  return u;
}

TEST(VariationUnit, WellFormedUnitsAndResultsOnly) {
  EXPECT_TRUE(well_formed(unit()));
  for (const auto& spoil : std::vector<std::function<void(qdwire::variation_unit_t&)>>{
           [](qdwire::variation_unit_t& u) { u.parents[2] = NAN; },
           [](qdwire::variation_unit_t& u) { u.n_parent_values = 3; },
           [](qdwire::variation_unit_t& u) { u.learner[1] = 8; },
           [](qdwire::variation_unit_t& u) { u.learning_rate = 0; },
           [](qdwire::variation_unit_t& u) { u.buffer_added = 0; },
           [](qdwire::variation_unit_t& u) { u.count = 0; }}) {
    qdwire::variation_unit_t u = unit();
    spoil(u);
    EXPECT_FALSE(well_formed(u));
  }
  qdwire::variation_result_t r{};
  r.status = qdwire::variation_result_t::STATUS_OK;
  r.genotype_dim = 3;
  r.count = 2;
  r.children.assign(6, 0.25f);
  r.n_child_values = 6;
  EXPECT_TRUE(result_fits(r, 2, 3));
  EXPECT_FALSE(result_fits(r, 1, 3));
  EXPECT_FALSE(result_fits(r, 2, 4));
  r.children[5] = INFINITY;
  EXPECT_FALSE(result_fits(r, 2, 3));
  qdwire::variation_result_t stale{};
  stale.status = qdwire::variation_result_t::STATUS_STALE;
  stale.genotype_dim = 3;
  stale.missing_first = {5};
  stale.missing_count = {10};
  stale.n_missing = 1;
  EXPECT_TRUE(result_fits(stale, 2, 3));
  stale.missing_count = {0};
  EXPECT_FALSE(result_fits(stale, 2, 3));
}

// A worker asked to replicate more than it can declines the unit (the master computes it)
// and says why, instead of answering "stale" every generation.
TEST(WorkerVariation, DeclinesUnitsOfABufferTooLargeToReplicate) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  WorkerOptions wo;
  wo.id = "w";
  wo.quiet = true;
  Worker worker(io, bus, wo);
  const Channels ch("QD");
  qdwire::variation_result_t answer{};
  bool answered = false;
  bus.subscribe(ch.variation_result(), [&](const std::string&, const uint8_t* d, size_t n) {
    answered = decode_exact(d, n, answer);
    io.stop();
  });
  config::TaskConfig task;
  task.set_name("ant_uni");
  task.mutable_robot()->set_episode_length(10);
  const TaskSpec spec = make_task_spec(task);
  qdwire::variation_unit_t u = unit();
  std::string bytes;
  task.SerializeToString(&bytes);
  u.task_config.assign(bytes.begin(), bytes.end());
  u.task_config_size = static_cast<int32_t>(bytes.size());
  u.genotype_dim = spec.genotype_dim;
  u.parents.assign(2 * static_cast<size_t>(spec.genotype_dim), 0.1f);
  u.n_parent_values = static_cast<int32_t>(u.parents.size());
  u.buffer_capacity = 100000000;  // x 27 observations: more than 2^28 floats
  bus.start();
  worker.start();
  boost::asio::steady_timer give_up(io, std::chrono::seconds(10));
  give_up.async_wait([&](const boost::system::error_code& ec) { if (!ec) io.stop(); });
  bus.publish_message(ch.variation("w"), u);
  io.run();
  worker.stop();
  ASSERT_TRUE(answered);
  EXPECT_EQ(answer.status, qdwire::variation_result_t::STATUS_BAD_UNIT);
  EXPECT_NE(answer.error.find("more than a worker replicates"), std::string::npos) << answer.error;
}

}  // namespace
}  // namespace qdfleet
