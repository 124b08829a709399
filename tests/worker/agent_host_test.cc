// A worker's agent host (worker/agent_host.h), fed the pieces the master sends
// (common/wire/agent_training.h): an agent it trains from the strings it holds must come out
// as the master's, bit for bit, whether its buffer came whole or as the transitions added
// to one it holds; it names what it lacks, refuses strings that do not hash to their digest
// and stays within its memory. The checks of the messages.
#include "worker/agent_host.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "common/rng.h"
#include "common/wire/agent_training.h"
#include "common/learning/agent_unit.h"

namespace qdfleet {
namespace {

using agent_training::digest_of;

constexpr int kObs = 4, kAct = 2;

AgentShape shape(AgentKind kind = AgentKind::kSac) {
  AgentShape s;
  s.kind = kind;
  s.obs_dim = kObs;
  s.action_dim = kAct;
  s.policy_hidden = {8};
  s.critic_hidden = {8, 8};
  s.batch_size = 8;
  s.buffer_capacity = 50;
  return s;
}

Trajectory random_episode(int steps, Rng& rng) {
  Trajectory t;
  t.obs.resize(kObs, steps + 1);
  t.actions.resize(kAct, steps);
  t.rewards.resize(steps);
  for (int i = 0; i < t.obs.size(); ++i) t.obs.data()[i] = static_cast<float>(rng.uniform() * 2 - 1);
  for (int i = 0; i < t.actions.size(); ++i) t.actions.data()[i] = static_cast<float>(rng.uniform() * 2 - 1);
  for (int i = 0; i < steps; ++i) t.rewards[i] = static_cast<float>(rng.uniform());
  return t;
}

// A master's agent with some transitions and a few training steps behind it.
Agent trained_agent(AgentKind kind, Rng& rng) {
  AgentHyperparameters h;
  h.discount = 0.95;
  Agent a(shape(kind), h, 11);
  for (int e = 0; e < 3; ++e) a.buffer().add(random_episode(10, rng));
  a.train(0, 5, 3);
  return a;
}

void give(AgentHost& host, int8_t kind, const std::string& bytes, int max_bytes = 1500) {
  for (const qdwire::agent_blob_t& p : blob_pieces(7, 0, kind, digest_of(bytes), bytes, max_bytes)) {
    ASSERT_TRUE(well_formed(p));
    EXPECT_EQ(host.add(p), "");
  }
}

qdwire::train_unit_t unit_for(const Agent& a, const AgentShape& s, int steps, uint64_t key) {
  qdwire::train_unit_t u{};
  u.run_id = 7;
  u.unit_id = 1;
  write_agent_fields(s, a.hyperparameters(), u);
  u.steps = steps;
  u.key = static_cast<int64_t>(key);
  u.learner_digest = digest_of(a.save_learner());
  u.buffer_id = u.buffer_blob = digest_of(a.buffer().save());
  u.piece_bytes = 1500;
  return u;
}

TEST(AgentHost, TrainsAnAgentAsTheMasterWouldFromWholeStringsAndThenFromNewTransitions) {
  for (AgentKind kind : {AgentKind::kSac, AgentKind::kTd3}) {
    Rng rng(5);
    Agent master = trained_agent(kind, rng);
    AgentHost host(size_t{64} << 20);
    give(host, qdwire::agent_blob_t::KIND_LEARNER, master.save_learner());
    give(host, qdwire::agent_blob_t::KIND_BUFFER, master.buffer().save());
    qdwire::train_unit_t u = unit_for(master, shape(kind), 20, 41);
    ASSERT_TRUE(well_formed(u));
    AgentHost::Trained t = host.train(u);
    ASSERT_TRUE(t.missing.empty());
    master.train(0, 20, 41);
    EXPECT_EQ(t.learner, master.save_learner());
    EXPECT_EQ(t.digest, digest_of(t.learner));

    // Next generation: new transitions only; the host holds the learner it trained and the
    // buffer it trained on.
    const qdwire::train_unit_t previous = u;
    const int64_t before = master.buffer().added();
    master.buffer().add(random_episode(12, rng));  // the ring wraps: 42 of 50
    master.buffer().add(random_episode(12, rng));
    const std::string transitions = master.buffer().save_since(before);
    give(host, qdwire::agent_blob_t::KIND_TRANSITIONS, transitions);
    u = unit_for(master, shape(kind), 15, 42);
    u.base_id = previous.buffer_id;
    u.buffer_blob = digest_of(transitions);
    u.buffer_id = agent_training::buffer_after(u.base_id, u.buffer_blob);
    ASSERT_TRUE(well_formed(u));
    t = host.train(u);
    ASSERT_TRUE(t.missing.empty());
    master.train(0, 15, 42);
    EXPECT_EQ(t.learner, master.save_learner());
    // The buffer it built is kept under its name: the same unit needs no transitions now.
    u.base_id.clear();
    u.buffer_blob = u.buffer_id;
    EXPECT_TRUE(host.train(u).missing.empty());
  }
}

TEST(AgentHost, NamesWhatItLacksAndRefusesStringsThatDoNotHashToTheirDigest) {
  Rng rng(6);
  const Agent master = trained_agent(AgentKind::kSac, rng);
  AgentHost host(size_t{64} << 20);
  qdwire::train_unit_t u = unit_for(master, shape(), 5, 1);
  EXPECT_EQ(host.train(u).missing, (std::vector<std::string>{u.learner_digest, u.buffer_id}));
  // A piece altered on the way: the whole string is refused, and still missing.
  const std::string learner = master.save_learner();
  std::vector<qdwire::agent_blob_t> pieces =
      blob_pieces(7, 0, qdwire::agent_blob_t::KIND_LEARNER, digest_of(learner), learner, 1500);
  ASSERT_GT(pieces.size(), 1u);
  pieces[1].bytes[3] ^= 1;
  std::string refused;
  for (const auto& p : pieces) refused += host.add(p);
  EXPECT_NE(refused.find("do not hash"), std::string::npos) << refused;
  EXPECT_EQ(host.train(u).missing, (std::vector<std::string>{u.learner_digest, u.buffer_id}));
  give(host, qdwire::agent_blob_t::KIND_LEARNER, learner);
  give(host, qdwire::agent_blob_t::KIND_BUFFER, master.buffer().save());
  EXPECT_TRUE(host.train(u).missing.empty());
  // A base it does not hold, then transitions it lacks.
  qdwire::train_unit_t delta = u;
  delta.base_id = digest_of("another buffer");
  delta.buffer_blob = digest_of("some transitions");
  delta.buffer_id = agent_training::buffer_after(delta.base_id, delta.buffer_blob);
  EXPECT_EQ(host.train(delta).missing, std::vector<std::string>{delta.base_id});
  delta.base_id = u.buffer_id;
  delta.buffer_id = agent_training::buffer_after(delta.base_id, delta.buffer_blob);
  EXPECT_EQ(host.train(delta).missing, std::vector<std::string>{delta.buffer_blob});
  // A name that is not the base's with the transitions: refused, not trained.
  const std::string none = master.buffer().save_since(master.buffer().added());
  give(host, qdwire::agent_blob_t::KIND_TRANSITIONS, none);
  delta.buffer_blob = digest_of(none);
  delta.buffer_id = digest_of("a wrong name");
  EXPECT_THROW(host.train(delta), std::runtime_error);
  // Strings of another shape: refused.
  qdwire::train_unit_t wide = u;
  wide.obs_dim = kObs + 1;
  EXPECT_THROW(host.train(wide), std::exception);
  // Strings are known by their contents: another run (a resumed master's) may use them.
  u.run_id = 8;
  u.epoch = 1;
  EXPECT_TRUE(host.train(u).missing.empty());
}

TEST(AgentHost, StaysWithinItsMemoryDroppingTheLeastRecentlyUsed) {
  AgentHost host(10000);
  for (int k = 0; k < 40; ++k) give(host, qdwire::agent_blob_t::KIND_LEARNER, std::string(1000, static_cast<char>(k)));
  EXPECT_LE(host.bytes(), 10000u);
  EXPECT_GE(host.evicted(), 30u);
  qdwire::agent_blob_t huge = blob_pieces(7, 0, 0, digest_of("y"), std::string(20000, 'y'), 1500)[0];
  huge.digest = digest_of(std::string(20000, 'y'));
  EXPECT_NE(host.add(huge), "");
}

TEST(AgentTraining, MessagesOutOfRangeAreNotWellFormed) {
  Rng rng(7);
  const Agent a = trained_agent(AgentKind::kSac, rng);
  const qdwire::train_unit_t good = unit_for(a, shape(), 5, 1);
  ASSERT_TRUE(well_formed(good));
  std::vector<std::function<void(qdwire::train_unit_t&)>> bad = {
      [](auto& u) { u.kind = 2; },
      [](auto& u) { u.obs_dim = 0; },
      [](auto& u) { u.n_policy_hidden = 3; },
      [](auto& u) { u.critic_hidden = {0, 8}; },
      [](auto& u) { u.hyperparameters[2] = NAN; },
      [](auto& u) { u.n_hyperparameters = 1; },
      [](auto& u) { u.tau = 0; },
      [](auto& u) { u.steps = -1; },
      [](auto& u) { u.learner_digest = "abc"; },
      [](auto& u) { u.buffer_blob = digest_of("other"); },  // a whole buffer is named by its digest
      [](auto& u) { u.piece_bytes = 10; },
      [](auto& u) { u.reply_address = "not an address"; },
  };
  for (size_t k = 0; k < bad.size(); ++k) {
    qdwire::train_unit_t u = good;
    bad[k](u);
    EXPECT_FALSE(well_formed(u)) << k;
  }
  qdwire::agent_blob_t p = blob_pieces(7, 0, 0, digest_of("abc"), "abc", 1500)[0];
  ASSERT_TRUE(well_formed(p));
  p.offset = 2;
  EXPECT_FALSE(well_formed(p));
  p.offset = 0;
  p.n_bytes = 2;
  EXPECT_FALSE(well_formed(p));
  qdwire::train_result_t r{};
  r.worker_id = "w";
  r.learner_digest = digest_of("abc");
  r.total = 3;
  r.bytes = {1, 2, 3};
  r.n_bytes = 3;
  EXPECT_TRUE(well_formed(r));
  r.status = qdwire::train_result_t::STATUS_STALE;
  EXPECT_FALSE(well_formed(r));  // a stale answer carries names, not bytes
  r.bytes.clear();
  r.n_bytes = 0;
  r.missing = {digest_of("x")};
  r.n_missing = 1;
  EXPECT_TRUE(well_formed(r));
  r.missing = {"../etc"};
  EXPECT_FALSE(well_formed(r));
}

}  // namespace
}  // namespace qdfleet
