// Test helper: writes an LCM log file with one message of every wire type, with known
// field values, and the same STATUS once more with an HMAC tag (as a fleet started with
// --key-file sends it). Readers under test (qd-log, qd-top --log, the Java decoder) must
// decode all of it.
//   qd-wire-sample OUT.lcmlog
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/wire/message_auth.h"
#include "common/wire/transport.h"
#include "qdwire/agent_blob_t.hpp"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/variation_unit_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/train_result_t.hpp"
#include "qdwire/train_unit_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace {

constexpr int64_t kStart = 1700000000000000;  // fixed times: reproducible output

void write(lcm::LogFile& log, int64_t t, const std::string& channel, std::vector<uint8_t> data) {
  lcm::LogEvent ev;
  ev.timestamp = t;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(data.size());
  ev.data = data.data();
  if (log.writeEvent(&ev) != 0) throw std::runtime_error("cannot write the log");
}

qdwire::worker_heartbeat_t heartbeat(const std::string& id, const std::string& host, int64_t t, int64_t evals,
                                     double busy) {
  qdwire::worker_heartbeat_t hb{};
  hb.utime = t;
  hb.worker_id = id;
  hb.host = host;
  hb.pid = id == "w1" ? 4242 : 4343;
  hb.threads = 2;
  hb.run_id = 0x5eed;
  hb.epoch = 0;
  hb.free_slots = 1;
  hb.last_seq_received = 7;
  hb.replies_sent = 0;
  hb.units_received = 9;
  hb.units_done = 8;
  hb.evaluations_done = evals;
  hb.units_rejected = 0;
  hb.busy_seconds = busy;
  hb.n_warnings = 0;
  hb.tasks = {"arm", "example_rastrigin@1"};
  hb.n_tasks = 2;
  return hb;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: qd-wire-sample OUT.lcmlog\n");
    return 2;
  }
  try {
    lcm::LogFile log(argv[1], "w");
    if (!log.good()) throw std::runtime_error(std::string("cannot create ") + argv[1]);

    write(log, kStart, "QD/HEARTBEAT", qdfleet::encode_message(heartbeat("w1", "hostA", kStart, 1000, 1.0)));
    write(log, kStart + 1000, "QD/HEARTBEAT", qdfleet::encode_message(heartbeat("w2", "hostB", kStart, 500, 0.5)));

    qdwire::work_request_t req;
    req.utime = kStart + 2000;
    req.worker_id = "w1";
    req.run_id = 0x5eed;
    req.epoch = 0;
    req.free_slots = 2;
    req.last_seq_received = 7;
    req.missing_parents = {17};
    req.n_missing = 1;
    write(log, req.utime, "QD/REQUEST", qdfleet::encode_message(req));

    qdwire::eval_batch_t batch;
    batch.utime = kStart + 3000;
    batch.run_id = 0x5eed;
    batch.epoch = 0;
    batch.unit_id = 31;
    batch.worker_seq = 8;
    batch.trajectory_chunk_rows = 100;
    batch.generation = 3;
    batch.first_index = 100;
    batch.task_config = {0x0a, 0x03, 'a', 'r', 'm'};
    batch.task_config_size = static_cast<int32_t>(batch.task_config.size());
    batch.count = 2;
    batch.genotype_dim = 3;
    batch.episode_seeds = {11, 12};
    batch.n_bases = 1;
    batch.bases = {0.25f, 0.5f, 0.75f};
    batch.n_base_values = 3;
    batch.base_index = {0, 0};
    batch.noise_scale = {0.0f, 0.02f};
    batch.noise_key = {0, 99};
    // The second candidate: an isoline child of the base and elite 17, held by the worker.
    batch.parent_elite = {17};
    batch.parent_digest = {0x1234};
    batch.n_parent_refs = 1;
    batch.n_line = 2;
    batch.partner_index = {-1, 1};
    batch.line_scale = {0.0f, 0.2f};
    batch.iso_element = {0, 600};
    batch.line_element = {0, 1000};
    batch.n_exploration = 2;
    batch.exploration = {0.0f, 0.1f};
    write(log, batch.utime, "QD/WORK/w1", qdfleet::encode_message(batch));

    qdwire::eval_result_t res;
    res.utime = kStart + 4000;
    res.run_id = 0x5eed;
    res.epoch = 0;
    res.unit_id = 31;
    res.worker_id = "w1";
    res.status = qdwire::eval_result_t::STATUS_OK;
    res.count = 2;
    res.descriptor_dim = 2;
    res.fitness = {-0.5, -0.25};
    res.descriptors = {0.1, 0.2, 0.3, 0.4};
    res.n_descriptor_values = 4;
    res.valid = {true, false};
    res.eval_seconds = 0.002;
    res.n_steps = 2;
    res.steps = {1, 0};
    res.terminated = {true, false};
    res.trajectory_chunks = 1;
    qdwire::trajectory_chunk_t chunk;
    chunk.utime = kStart + 3900;
    chunk.run_id = 0x5eed;
    chunk.epoch = 0;
    chunk.unit_id = 31;
    chunk.worker_id = "w1";
    chunk.chunk = 0;
    chunk.obs_dim = 2;
    chunk.action_dim = 1;
    chunk.state_dim = 1;
    // One step (obs, action, reward, state descriptor), then the last obs and its state.
    chunk.values = {0.5f, -0.5f, 1.0f, 2.0f, 0.1f, 0.75f, -0.25f, 0.0f, 0.0f, 0.2f};
    chunk.n_values = 10;
    write(log, chunk.utime, "QD/TRAJECTORY", qdfleet::encode_message(chunk));
    write(log, res.utime, "QD/RESULT", qdfleet::encode_message(res));

    qdwire::master_status_t st;
    st.utime = kStart + 5000;
    st.run_id = 0x5eed;
    st.epoch = 1;
    st.experiment = "sample_run";
    st.generation = 12;
    st.evaluations = 2500;
    st.max_evaluations = 10000;
    st.eval_per_s = 1500;
    st.work_bytes_per_eval = 31;
    st.result_bytes_per_eval = 25;
    st.coverage = 42.5;
    st.qd_score = 123.25;
    st.max_fitness = -0.0625;
    st.workers_alive = 2;
    st.units_in_flight = 3;
    st.units_queued = 1;
    st.units_reissued = 4;
    st.results_duplicate = 5;
    st.units_quarantined = 0;
    st.reject_reasons = {"malformed result", "result from another run or epoch"};
    st.reject_counts = {2, 7};
    st.n_reject_reasons = 2;
    st.messages_rejected = 9;
    st.done = false;
    st.state = qdwire::master_status_t::STATE_RUNNING;
    st.n_warnings = 0;
    write(log, st.utime, "QD/STATUS", qdfleet::encode_message(st));

    // A run that computes policy-gradient children on the workers: a critic chunk, a
    // variation unit and its result.
    qdwire::learner_chunk_t lc;
    lc.utime = kStart + 6000;
    lc.run_id = 0x5eed;
    lc.generation = 12;
    lc.kind = qdwire::learner_chunk_t::KIND_CRITIC;
    lc.learner = 0;
    lc.total = 4;
    lc.first = 0;
    lc.width = 1;
    lc.values = {0.125f, -0.125f, 0.5f, 1.5f};
    lc.n_values = 4;
    write(log, lc.utime, "QD/LEARNER", qdfleet::encode_message(lc));
    qdwire::variation_unit_t vu;
    vu.utime = kStart + 7000;
    vu.run_id = 0x5eed;
    vu.unit_id = 40;
    vu.generation = 12;
    vu.task_config = {0x0a, 0x03, 'a', 'n', 't'};
    vu.task_config_size = 5;
    vu.critic_hidden = {256, 256};
    vu.n_critic_hidden = 2;
    vu.steps = 100;
    vu.learning_rate = 0.001;
    vu.batch_size = 256;
    vu.buffer_added = 5000;
    vu.buffer_capacity = 1000000;
    vu.genotype_dim = 2;
    vu.count = 1;
    vu.learner = {0};
    vu.key = {77};
    vu.parents = {0.25f, -0.75f};
    vu.n_parent_values = 2;
    write(log, vu.utime, "QD/VARIATION/w1", qdfleet::encode_message(vu));
    qdwire::variation_result_t vr;
    vr.utime = kStart + 8000;
    vr.run_id = 0x5eed;
    vr.unit_id = 40;
    vr.worker_id = "w1";
    vr.status = qdwire::variation_result_t::STATUS_STALE;
    vr.genotype_dim = 2;
    vr.count = 0;
    vr.n_child_values = 0;
    vr.missing_first = {4000};
    vr.missing_count = {1000};
    vr.n_missing = 1;
    vr.missing_critics = {0};
    vr.n_missing_critics = 1;
    vr.seconds = 0.001;
    write(log, vr.utime, "QD/VARIATION_RESULT", qdfleet::encode_message(vr));

    qdwire::parent_genotypes_t parents{};
    parents.utime = kStart + 9000;
    parents.run_id = 0x5eed;
    parents.epoch = 0;
    parents.genotype_dim = 2;
    parents.count = 2;
    parents.elite = {17, 18};
    parents.values = {0.5f, 0.25f, -1.0f, 1.0f};
    parents.n_values = 4;
    write(log, parents.utime, "QD/PARENTS", qdfleet::encode_message(parents));

    // A PBT agent trained on a worker: a piece of its learner, the unit, the answer.
    const std::string digest(64, 'a');
    qdwire::agent_blob_t blob{};
    blob.utime = kStart + 9100;
    blob.run_id = 0x5eed;
    blob.kind = qdwire::agent_blob_t::KIND_LEARNER;
    blob.digest = digest;
    blob.total = 4;
    blob.bytes = {1, 2, 3, 4};
    blob.n_bytes = 4;
    write(log, blob.utime, "QD/AGENT/w1", qdfleet::encode_message(blob));
    qdwire::train_unit_t tu{};
    tu.utime = kStart + 9200;
    tu.run_id = 0x5eed;
    tu.unit_id = 41;
    tu.generation = 13;
    tu.agent = 3;
    tu.obs_dim = 27;
    tu.action_dim = 8;
    tu.policy_hidden = {256, 256};
    tu.n_policy_hidden = 2;
    tu.critic_hidden = {256, 256};
    tu.n_critic_hidden = 2;
    tu.batch_size = 256;
    tu.tau = 0.005;
    tu.buffer_capacity = 100000;
    tu.hyperparameters = {0.99, 3e-4, 3e-4, 3e-4, 1, 0.2, 0.5, 0.1};
    tu.n_hyperparameters = 8;
    tu.steps = 5000;
    tu.key = 99;
    tu.learner_digest = digest;
    tu.buffer_id = tu.buffer_blob = std::string(64, 'b');
    tu.piece_bytes = 60000;
    write(log, tu.utime, "QD/TRAIN/w1", qdfleet::encode_message(tu));
    qdwire::train_result_t tr{};
    tr.utime = kStart + 9300;
    tr.run_id = 0x5eed;
    tr.unit_id = 41;
    tr.worker_id = "w1";
    tr.status = qdwire::train_result_t::STATUS_STALE;
    tr.missing = {std::string(64, 'b')};
    tr.n_missing = 1;
    write(log, tr.utime, "QD/TRAIN_RESULT", qdfleet::encode_message(tr));

    // A second round of heartbeats one second later (rates), and a signed STATUS.
    write(log, kStart + 1000000, "QD/HEARTBEAT", qdfleet::encode_message(heartbeat("w1", "hostA", kStart + 1000000, 2000, 2.5)));
    write(log, kStart + 1001000, "QD/HEARTBEAT", qdfleet::encode_message(heartbeat("w2", "hostB", kStart + 1000000, 1000, 1.5)));
    st.utime = kStart + 1005000;
    st.generation = 13;
    st.evaluations = 2600;
    std::vector<uint8_t> signed_status = qdfleet::encode_message(st);
    const qdfleet::MessageAuth auth("sample-key-0123456789abcdef");
    const size_t n = signed_status.size();
    signed_status.resize(n + qdfleet::MessageAuth::kTagSize);
    auth.sign("QD/STATUS", signed_status.data(), n, signed_status.data() + n);
    write(log, st.utime, "QD/STATUS", signed_status);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qd-wire-sample: %s\n", e.what());
    return 1;
  }
  return 0;
}
