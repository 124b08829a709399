// Randomised hostile input (fixed seed): every message type, valid encodings mutated by
// truncation, extension, bit flips and random bytes, published on every channel of an
// in-process fleet while it runs. The run must finish with exactly the archive of a clean
// run, and the master must have counted the rejects. Mutated requests and heartbeats can
// impersonate workers that take units and vanish; without a key that is the documented
// limit of the threat model, so quarantine is kept out of the way (max_attempts) here.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/post.hpp>
#include <filesystem>

#include "common/rng.h"
#include "common/wire/transport.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "master/run/master.h"
#include "common/wire/agent_training.h"
#include "master/emitters/emitter_capabilities.h"
#include "master/emitters/pbt_me.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/variation_unit_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"
#include "worker/worker.h"

namespace qdfleet {
namespace {

const char* kConfig = R"(
name: "hostile"
seed: 8
task { name: "arm" arm { dof: 10 } }
archive { grid { shape: [12, 12] } }
emitter { map_elites { batch_size: 48 } }
budget { max_evaluations: 6000 }
scheduler { lease_floor_s: 0.05 worker_timeout_s: 0.5 max_attempts: 1000 }
output { checkpoint_every: 0 }
)";

// PGA-ME on short ant_uni episodes: units that ask for trajectories, chunks on the wire.
const char* kPgaMeConfig = R"(
name: "hostile_pga_me"
seed: 8
task { name: "ant_uni" robot { episode_length: 8 hidden_sizes: [8, 8] } }
archive { grid { shape: [3, 3, 3, 3] } }
emitter { pga_me { batch_size: 12 learner { pg_training_steps: 3 critic_training_steps: 4 critic_hidden: [16, 16]
                   transitions_batch_size: 16 replay_buffer_size: 500 } } }
budget { max_evaluations: 120 }
scheduler { unit_size: 3 lease_floor_s: 0.05 worker_timeout_s: 0.5 max_attempts: 1000 }
output { checkpoint_every: 0 }
)";

// The same with the policy-gradient children computed on the worker too.
const char* kPgaMeWorkersConfig = R"(
name: "hostile_pga_me"
seed: 8
task { name: "ant_uni" robot { episode_length: 8 hidden_sizes: [8, 8] } }
archive { grid { shape: [3, 3, 3, 3] } }
emitter { pga_me { batch_size: 12 learner { pg_training_steps: 3 critic_training_steps: 4 critic_hidden: [16, 16]
                   transitions_batch_size: 16 replay_buffer_size: 500 } threads: 1 } }
budget { max_evaluations: 120 }
scheduler { unit_size: 3 lease_floor_s: 0.05 worker_timeout_s: 0.5 max_attempts: 1000
            policy_gradients_on_workers: true }
output { checkpoint_every: 0 }
)";

// PBT-ME with its agents trained on the worker too (scheduler.agents_on_workers).
const char* kPbtMeConfig = R"(
name: "hostile_pbt_me"
seed: 8
task { name: "ant_uni" robot { episode_length: 8 hidden_sizes: [8, 8] policy_head: TANH_GAUSSIAN } }
archive { grid { shape: [3, 3, 3, 3] } }
emitter { pbt_me { agents { population: 6 training_steps: 30 exploration_episodes: 2 transitions_batch_size: 16
                            critic_hidden: [16, 16] replay_buffer_size: 500 threads: 1 }
                   offspring: 6 worst_fraction: 0.2 best_fraction: 0.2 archive_fraction: 0.4 } }
budget { max_evaluations: 150 }
scheduler { unit_size: 3 lease_floor_s: 0.05 worker_timeout_s: 0.5 max_attempts: 1000 }
output { checkpoint_every: 0 }
)";

// One valid message of each type; ids chosen so that even an intact copy must be rejected
// or be harmless (another run, unknown units, a worker id nobody uses).
std::vector<std::pair<std::string, std::vector<uint8_t>>> templates(const Channels& ch) {
  std::vector<std::pair<std::string, std::vector<uint8_t>>> t;
  qdwire::eval_result_t r{};
  r.run_id = 12345;
  r.unit_id = 7;
  r.worker_id = "w";
  r.count = 3;
  r.descriptor_dim = 2;
  r.fitness = {0.1, 0.2, 0.3};
  r.n_descriptor_values = 6;
  r.descriptors = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  r.valid = {1, 1, 1};
  t.emplace_back(ch.result(), encode_message(r));
  qdwire::work_request_t q{};
  q.worker_id = "intruder";
  q.free_slots = 2;
  t.emplace_back(ch.request(), encode_message(q));
  qdwire::worker_heartbeat_t h{};
  h.worker_id = "intruder";
  h.host = "h";
  h.threads = 2;
  h.own_address = "239.255.130.4:8000";
  t.emplace_back(ch.heartbeat(), encode_message(h));
  qdwire::master_status_t s{};
  s.run_id = 999;
  s.experiment = "x";
  t.emplace_back(ch.status(), encode_message(s));
  qdwire::eval_batch_t u{};
  u.run_id = 999;
  u.unit_id = 1;
  u.count = 2;
  u.genotype_dim = 10;
  u.episode_seeds = {1, 2};
  u.n_bases = 1;
  u.n_base_values = 10;
  u.bases.assign(10, 0.5f);
  u.base_index = {0, 0};
  u.noise_scale = {0.0f, 0.02f};
  u.noise_key = {0, 9};
  config::TaskConfig task;
  task.mutable_arm()->set_dof(10);
  std::string tb;
  task.SerializeToString(&tb);
  u.task_config.assign(tb.begin(), tb.end());
  u.task_config_size = static_cast<int32_t>(tb.size());
  t.emplace_back(ch.work("w"), encode_message(u));
  qdwire::trajectory_chunk_t c{};
  c.run_id = 12345;
  c.unit_id = 7;
  c.worker_id = "w";
  c.obs_dim = 27;
  c.action_dim = 8;
  c.state_dim = 4;
  c.values.assign(2 * 40, 0.5f);
  c.n_values = 2 * 40;
  t.emplace_back(ch.trajectory(), encode_message(c));
  qdwire::learner_chunk_t l{};
  l.run_id = 999;
  l.kind = qdwire::learner_chunk_t::KIND_OBSERVATIONS;
  l.total = 500;
  l.first = 3;
  l.width = 27;
  l.values.assign(2 * 27, 0.5f);
  l.n_values = 2 * 27;
  t.emplace_back(ch.learner(), encode_message(l));
  qdwire::variation_unit_t v{};
  v.run_id = 999;
  v.unit_id = 2;
  v.task_config = u.task_config;
  v.task_config_size = u.task_config_size;
  v.steps = 2;
  v.learning_rate = 0.001;
  v.batch_size = 4;
  v.buffer_added = 10;
  v.buffer_capacity = 500;
  v.genotype_dim = 10;
  v.count = 1;
  v.learner = {0};
  v.key = {5};
  v.parents.assign(10, 0.25f);
  v.n_parent_values = 10;
  t.emplace_back(ch.variation("w"), encode_message(v));
  qdwire::variation_result_t vr{};
  vr.run_id = 12345;
  vr.unit_id = 3;
  vr.worker_id = "w";
  vr.genotype_dim = 10;
  vr.count = 1;
  vr.children.assign(10, 0.5f);
  vr.n_child_values = 10;
  t.emplace_back(ch.variation_result(), encode_message(vr));
  qdwire::agent_blob_t blob = blob_pieces(999, 0, qdwire::agent_blob_t::KIND_BUFFER,
                                          agent_training::digest_of("abcd"), "abcd", 1000)[0];
  t.emplace_back(ch.agent("w"), encode_message(blob));
  qdwire::train_unit_t tu{};
  tu.run_id = 999;
  tu.unit_id = 4;
  tu.obs_dim = 27;
  tu.action_dim = 8;
  tu.batch_size = 4;
  tu.tau = 0.005;
  tu.buffer_capacity = 500;
  tu.hyperparameters.assign(AgentHyperparameters::kCount, 0.5);
  tu.n_hyperparameters = AgentHyperparameters::kCount;
  tu.steps = 3;
  tu.learner_digest = agent_training::digest_of("a learner");
  tu.buffer_id = tu.buffer_blob = blob.digest;
  tu.piece_bytes = 60000;
  t.emplace_back(ch.train("w"), encode_message(tu));
  qdwire::train_result_t tr{};
  tr.run_id = 12345;
  tr.unit_id = 5;
  tr.worker_id = "w";
  tr.learner_digest = agent_training::digest_of("abc");
  tr.total = 3;
  tr.bytes = {1, 2, 3};
  tr.n_bytes = 3;
  t.emplace_back(ch.train_result(), encode_message(tr));
  return t;
}

// Well-formed answers to a live train unit that beat the worker's, each whole in one piece:
// from the worker it was sent to, a learner of the right size that is not a learner (its
// digest right), one whose bytes do not hash to the digest it names, one of another size;
// and one from a worker it was not sent to. All must be refused.
std::vector<std::vector<uint8_t>> forged_train_results(const qdwire::train_unit_t& unit, size_t learner_size,
                                                       Rng& rng) {
  std::vector<std::vector<uint8_t>> out;
  for (int k = 0; k < 4; ++k) {
    qdwire::train_result_t r{};
    r.run_id = unit.run_id;
    r.epoch = unit.epoch;
    r.unit_id = unit.unit_id;
    r.worker_id = k == 3 ? "intruder" : "w";
    std::string bytes(k == 2 ? learner_size + 4 : learner_size, '\0');
    for (char& b : bytes) b = static_cast<char>(rng.next_u64());
    r.learner_digest = agent_training::digest_of(k == 1 ? bytes + "x" : bytes);
    r.total = static_cast<int64_t>(bytes.size());
    r.bytes.assign(bytes.begin(), bytes.end());
    r.n_bytes = static_cast<int32_t>(r.bytes.size());
    out.push_back(encode_message(r));
  }
  return out;
}

// Well-formed answers to a live variation unit that beat the worker's: a NaN child from the
// worker it was sent to (`holder`: "w", or the hostile traffic's fake "intruder" while it
// is taken for alive), and finite children from one it was not sent to. Both must be refused.
std::vector<std::vector<uint8_t>> forged_variation_results(const qdwire::variation_unit_t& unit,
                                                           const std::string& holder) {
  std::vector<std::vector<uint8_t>> out;
  for (const std::string& worker : {holder, std::string(holder == "w" ? "intruder" : "w")}) {
    qdwire::variation_result_t r{};
    r.run_id = unit.run_id;
    r.epoch = unit.epoch;
    r.unit_id = unit.unit_id;
    r.worker_id = worker;
    r.genotype_dim = unit.genotype_dim;
    r.count = unit.count;
    r.children.assign(static_cast<size_t>(unit.count) * unit.genotype_dim, 0.125f);
    if (r.worker_id == holder) r.children[r.children.size() / 2] = NAN;
    r.n_child_values = static_cast<int32_t>(r.children.size());
    out.push_back(encode_message(r));
  }
  return out;
}

// A well-formed chunk of the live run for a unit that may be in flight, with a NaN among
// its values: it must be refused, and the genuine chunk must still complete the unit.
std::vector<uint8_t> forged_chunk(int64_t run_id, Rng& rng) {
  qdwire::trajectory_chunk_t c{};
  c.run_id = run_id;
  c.unit_id = 1 + static_cast<int64_t>(rng.index(40));
  c.worker_id = "w";
  c.chunk = static_cast<int32_t>(rng.index(2));
  c.obs_dim = 27;
  c.action_dim = 8;
  c.state_dim = 4;
  const int rows = 1 + static_cast<int>(rng.index(9));
  c.values.assign(static_cast<size_t>(rows) * 40, 0.25f);
  c.values[rng.index(c.values.size())] = NAN;
  c.n_values = static_cast<int32_t>(c.values.size());
  return encode_message(c);
}

struct Outcome {
  checkpoint::Checkpoint checkpoint;
  RunSummary summary;
  uint64_t injected = 0;
  int64_t worker_rejected = 0;  // messages the worker refused
};

Outcome run(int hostile_messages, const char* config = kConfig) {
  Experiment e = Experiment::create(parse_config_text(config, "test"));
  const bool trajectories = capability<LearnsFromTrajectories>(*e.emitter) != nullptr;
  const bool variation = e.config.scheduler().policy_gradients_on_workers();
  const bool training = e.config.scheduler().agents_on_workers();
  const auto* agents = dynamic_cast<const PopulationEmitter*>(e.emitter.get());
  const size_t learner_size = agents ? agents->agents().front().save_learner().size() : 0;
  char tmpl[] = "/tmp/qdfleet-hostile-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  WorkerOptions wo;
  wo.id = "w";
  wo.threads = 2;
  wo.quiet = true;
  Worker worker(io, bus, wo);
  MasterOptions mo;
  mo.out_dir = dir;
  mo.quiet = true;
  mo.final_status_repeats = 0;  // nobody listens for the end here
  Outcome out;
  bool out_injected_all = false;
  Master master(io, bus, e, mo);
  // The run ends when the master is done and every hostile message has gone out: the test
  // does not depend on how long the run takes against the injection.
  bool finished = false;
  auto stop_when_done = [&] {
    if (finished && out_injected_all) io.stop();
  };
  master.on_finished = [&](int) {
    finished = true;
    stop_when_done();
  };

  const Channels ch("QD");
  const auto base = templates(ch);
  Rng rng(derive_key(77, 1));
  // 20 hostile messages, then whatever the bus and the fleet have queued, then 20 more: the
  // hostile traffic is interleaved with the run's by the order of handlers, not by a clock.
  std::function<void()> inject = [&] {
    for (int k = 0; k < 20 && out.injected < static_cast<uint64_t>(hostile_messages); ++k) {
      if (trajectories && rng.index(4) == 0) {
        const std::vector<uint8_t> m = forged_chunk(master.run_id(), rng);
        bus.publish(ch.trajectory(), m.data(), m.size());
        ++out.injected;
        continue;
      }
      const auto& [channel, valid] = base[rng.index(base.size())];
      std::vector<uint8_t> m = valid;
      switch (rng.index(5)) {
        case 0: m.resize(rng.index(m.size())); break;                       // truncated
        case 1: m.push_back(static_cast<uint8_t>(rng.next_u64())); break;   // oversized
        case 2:                                                             // bit flips
          for (int f = 0; f < 1 + static_cast<int>(rng.index(4)); ++f)
            m[rng.index(m.size())] ^= static_cast<uint8_t>(1u << rng.index(8));
          break;
        case 3:                                                             // random bytes
          m.resize(rng.index(300));
          for (auto& b : m) b = static_cast<uint8_t>(rng.next_u64());
          break;
        default: break;                                                     // intact
      }
      bus.publish(channel, m.data(), m.size());
      ++out.injected;
    }
    if (out.injected < static_cast<uint64_t>(hostile_messages)) {
      boost::asio::post(io, inject);
    } else {
      out_injected_all = true;
      stop_when_done();
    }
  };
  if (variation && hostile_messages > 0)
    bus.subscribe(ch.variation(".*"), [&](const std::string& channel, const uint8_t* d, size_t n) {
      qdwire::variation_unit_t unit;
      if (!decode_exact(d, n, unit) || unit.run_id != master.run_id()) return;
      const std::string holder = channel.substr(channel.rfind('/') + 1);
      for (const std::vector<uint8_t>& m : forged_variation_results(unit, holder))
        bus.publish(ch.variation_result(), m.data(), m.size());
    });
  Rng forger(derive_key(77, 2));
  if (training && hostile_messages > 0)
    bus.subscribe(ch.train(".*"), [&](const std::string&, const uint8_t* d, size_t n) {
      qdwire::train_unit_t unit;
      if (!decode_exact(d, n, unit) || unit.run_id != master.run_id()) return;
      for (const std::vector<uint8_t>& m : forged_train_results(unit, learner_size, forger))
        bus.publish(ch.train_result(), m.data(), m.size());
    });
  bus.start();
  worker.start();
  master.start();
  if (hostile_messages > 0) inject();
  else out_injected_all = true;
  io.run();
  worker.stop();
  out.worker_rejected = worker.units_rejected();
  out.summary = master.summary();
  out.checkpoint = read_checkpoint(dir + "/checkpoint.pb");
  std::filesystem::remove_all(dir);
  return out;
}

// Each reason was counted more than ten times, and the archive is the clean run's.
void expect_refused_and_unchanged(const Outcome& clean, const Outcome& hostile,
                                  std::initializer_list<const char*> reasons) {
  for (const char* reason : reasons)
    EXPECT_GT(hostile.summary.rejected.count(reason) ? hostile.summary.rejected.at(reason) : 0, 10u)
        << reason;
  std::string a, b;
  clean.checkpoint.archive().SerializeToString(&a);
  hostile.checkpoint.archive().SerializeToString(&b);
  EXPECT_EQ(a, b) << "the archive changed under hostile input";
}

TEST(HostileInput, FleetFinishesWithTheCleanArchiveAndCountsRejects) {
  const Outcome clean = run(0);
  const Outcome hostile = run(20000);
  EXPECT_EQ(hostile.injected, 20000u);
  EXPECT_EQ(hostile.summary.evaluations, clean.summary.evaluations);
  EXPECT_TRUE(hostile.summary.completed);
  // Every damaged kind of message was refused for its own reason.
  expect_refused_and_unchanged(clean, hostile, {"malformed result", "malformed request", "malformed heartbeat",
                                                "result from another run or epoch"});
}

TEST(HostileInput, TrajectoriesSurviveHostileChunksAndTheLearnerIsUntouched) {
  const Outcome clean = run(0, kPgaMeConfig);
  const Outcome hostile = run(4000, kPgaMeConfig);
  EXPECT_EQ(hostile.summary.evaluations, 120u);
  EXPECT_TRUE(hostile.summary.completed);
  expect_refused_and_unchanged(clean, hostile, {"malformed trajectory chunk", "trajectory from another run or epoch",
                                                "trajectory with non-finite values"});
  EXPECT_EQ(clean.checkpoint.emitter_state(), hostile.checkpoint.emitter_state())
      << "the learner or its buffer changed under hostile input";
}

TEST(HostileInput, PolicyGradientsOnTheWorkersSurviveHostileVariationTraffic) {
  const Outcome clean = run(0, kPgaMeConfig);  // the children on the master's threads only
  const Outcome hostile = run(4000, kPgaMeWorkersConfig);
  EXPECT_EQ(hostile.summary.evaluations, 120u);
  EXPECT_TRUE(hostile.summary.completed);
  // Each forged answer to a live unit (one each per unit sent) was refused. A unit is no
  // longer live when its message comes after its lease ran out and the master finished the
  // generation itself (a slow machine): at most one such unit per child taken over.
  const VariationCounts& v = hostile.summary.variation;
  const uint64_t live = v.units - std::min(v.units, v.taken_over);
  EXPECT_GT(live, 0u);
  for (const char* reason : {"variation result with wrong sizes or non-finite values", "variation result from another worker"})
    EXPECT_GE(hostile.summary.rejected.count(reason) ? hostile.summary.rejected.at(reason) : 0, live) << reason;
  expect_refused_and_unchanged(clean, hostile,
                               {"malformed variation result", "variation result from another run or epoch"});
  EXPECT_EQ(clean.checkpoint.emitter_state(), hostile.checkpoint.emitter_state())
      << "the learner or its buffer changed under hostile input";
  EXPECT_GT(hostile.summary.variation.by_workers, 0u) << "the worker computed no child";
  EXPECT_GT(hostile.worker_rejected, 10) << "the worker refused no hostile learner chunk or variation unit";
}

TEST(HostileInput, AgentsOnTheWorkersSurviveHostileTrainingTraffic) {
  const Outcome clean = run(0, kPbtMeConfig);  // the agents trained on the master's threads only
  config::ExperimentConfig c = parse_config_text(kPbtMeConfig, "test");
  c.mutable_scheduler()->set_agents_on_workers(true);
  const std::string workers_config = c.DebugString();
  const Outcome hostile = run(4000, workers_config.c_str());
  EXPECT_EQ(hostile.summary.evaluations, 150u);
  EXPECT_TRUE(hostile.summary.completed);
  // Each kind of forged answer was refused (those that came after their agent was trained
  // are of no consequence either way).
  for (const char* reason : {"train result with a learner of another shape",
                             "train result whose learner does not hash to its digest",
                             "train result with a learner of another size", "train result from another worker"})
    EXPECT_GE(hostile.summary.rejected.count(reason) ? hostile.summary.rejected.at(reason) : 0, 1u) << reason;
  expect_refused_and_unchanged(clean, hostile, {"malformed train result", "train result from another run or epoch"});
  EXPECT_EQ(clean.checkpoint.emitter_state(), hostile.checkpoint.emitter_state())
      << "an agent changed under hostile input";
  EXPECT_GT(hostile.summary.training.by_workers, 0u) << "the worker trained no agent";
  EXPECT_GT(hostile.worker_rejected, 10) << "the worker refused no hostile agent piece or train unit";
}

}  // namespace
}  // namespace qdfleet
