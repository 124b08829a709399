#include "master/run/fleet_training.h"

#include <algorithm>
#include <boost/asio/post.hpp>

#include "common/wire/agent_training.h"
#include "common/learning/agent_unit.h"
#include "qdwire/agent_blob_t.hpp"
#include "qdwire/train_unit_t.hpp"

namespace qdfleet {

namespace {
// Names believed held by one worker before the belief is dropped (a worker that lacks a name
// says so, and gets the agent whole).
constexpr size_t kMaxHeldNames = 4096;
// Learners assembled at once for one unit: the genuine one, and a few forged.
constexpr size_t kMaxAssemblies = 4;
// What goes out at once, and how often: whole buffers (25.6 MB each at the paper's size)
// sent in one burst can overflow a worker's socket buffer (4 MB recommended) when its io
// thread is slow to read (its cores busy training), and one lost piece costs the agent a
// resend. 1 MB each 4 ms: at most 250 MB/s.
constexpr size_t kBurstBytes = size_t{1} << 20;
constexpr auto kBurstPeriod = std::chrono::milliseconds(4);
}  // namespace

FleetTraining::FleetTraining(boost::asio::io_context& io, FleetRoutes& routes, const Channels& channels,
                             int64_t run_id, int32_t epoch, int max_bytes, int threads, RunReporter& reporter)
    : FleetJob(io, routes, channels, run_id, epoch, max_bytes, threads, reporter, "train result"), pace_timer_(io) {}

FleetTraining::~FleetTraining() { stop(); }

void FleetTraining::start(std::shared_ptr<TrainingWork> work, uint64_t generation,
                          const std::vector<std::pair<std::string, int>>& workers, std::function<void()> done) {
  stop();
  const uint64_t phase = begin(std::move(work), generation, std::move(done));
  const int n = work_->size(), p = work_->population();

  // The buffer each agent had at its last training, where a worker holds it.
  before_.assign(static_cast<size_t>(p), BufferName{});
  if (after_.size() == static_cast<size_t>(p))
    for (int a = 0; a < p; ++a) {
      const BufferName& b = after_[static_cast<size_t>(work_->buffer_origin(a))];
      if (b.added >= 0 && b.added == work_->added_before(a)) before_[static_cast<size_t>(a)] = b;
    }
  after_.assign(static_cast<size_t>(p), BufferName{});

  // The workers' units, then the master's own share and the order of its backups.
  std::vector<uint8_t> to_worker(static_cast<size_t>(n), 0);
  backup_jobs_.clear();
  for (const Assignment& a : assign_jobs(workers)) {
    fleet_training::Unit u;
    u.worker = a.worker;
    u.job = a.job;
    send(add_unit(std::move(u)), false);
    to_worker[static_cast<size_t>(a.job)] = 1;
    backup_jobs_.push_back(a.job);
  }
  own_jobs_.clear();
  for (int j = 0; j < n; ++j)
    if (!to_worker[static_cast<size_t>(j)]) own_jobs_.push_back(j);
  next_own_ = static_cast<int>(own_jobs_.size()) - 1;
  next_backup_ = static_cast<int>(backup_jobs_.size()) - 1;
  taken_over_ = 0;
  by_master_ = 0;
  start_threads([this, phase, w = work_] { compute_locally(phase, w); });
  // Nothing to train (an empty population): done at once, after this call.
  boost::asio::post(io_, [this, phase] {
    if (phase == phase_ && work_) check_complete();
  });
}

std::vector<FleetTraining::Assignment> FleetTraining::assign_jobs(
    const std::vector<std::pair<std::string, int>>& workers) {
  const int n = work_->size();
  int worker_threads = 0;
  for (const auto& w : workers) worker_threads += std::max(1, w.second);
  // About as many agents a thread as the master's threads take, each worker by its threads.
  const int share = worker_threads == 0 ? 0 : (n * worker_threads) / (worker_threads + threads_);
  std::map<std::string, int> room, queued, threads_of;
  for (const auto& w : workers) {
    threads_of[w.first] = std::max(1, w.second);
    room[w.first] = (share * threads_of[w.first] + worker_threads - 1) / std::max(1, worker_threads);
  }
  std::vector<Assignment> out;
  std::vector<uint8_t> taken(static_cast<size_t>(n), 0);
  auto assign = [&](int job, const std::string& worker) {
    taken[static_cast<size_t>(job)] = 1;
    --room[worker];
    out.push_back({job, worker, queued[worker]++ / threads_of[worker]});
  };
  // First the agents whose buffer a worker holds, to that worker; then the others in turn.
  for (int j = 0; j < n && static_cast<int>(out.size()) < share; ++j) {
    const BufferName& b = before_[static_cast<size_t>(work_->job(j).agent)];
    if (b.added < 0) continue;
    for (const auto& w : workers)
      if (room[w.first] > 0 && held_[w.first].count(b.name) > 0) {
        assign(j, w.first);
        break;
      }
  }
  size_t turn = 0;
  for (int j = 0; j < n && static_cast<int>(out.size()) < share; ++j) {
    if (taken[static_cast<size_t>(j)]) continue;
    while (room[workers[turn % workers.size()].first] <= 0) ++turn;  // some worker has room
    assign(j, workers[turn++ % workers.size()].first);
  }
  // Backups are taken from the back: the agents the workers reach last at the end.
  std::stable_sort(out.begin(), out.end(), [](const Assignment& a, const Assignment& b) { return a.reached < b.reached; });
  return out;
}

void FleetTraining::send_string(const std::string& worker, int8_t kind, const std::string& digest,
                                const std::string& bytes) {
  for (qdwire::agent_blob_t& piece : blob_pieces(run_id_, epoch_, kind, digest, bytes, max_bytes_)) {
    const size_t size = static_cast<size_t>(piece.getEncodedSize());
    queue(size, [this, worker, piece = std::move(piece)]() mutable {
      routes_.bus_for(worker).publish_message(channels_.agent(worker), std::move(piece));
    });
  }
  std::set<std::string>& held = held_[worker];
  if (held.size() >= kMaxHeldNames) held.clear();
  held.insert(digest);
}

void FleetTraining::send(int64_t unit_id, bool whole) {
  fleet_training::Unit& u = units_.at(unit_id);
  const TrainingWork::Job& job = work_->job(u.job);
  const Agent& agent = work_->agent_of(u.job);
  std::set<std::string>& held = held_[u.worker];

  const std::string learner = agent.save_learner();
  const std::string learner_digest = agent_training::digest_of(learner);
  u.learner_size = static_cast<int64_t>(learner.size());
  if (whole || held.count(learner_digest) == 0)
    send_string(u.worker, qdwire::agent_blob_t::KIND_LEARNER, learner_digest, learner);

  qdwire::train_unit_t m{};
  const BufferName& base = before_[static_cast<size_t>(job.agent)];
  const ReplayBuffer& buffer = agent.buffer();
  BufferName name;
  name.added = buffer.added();
  if (!whole && base.added >= 0 && held.count(base.name) > 0) {
    ++counts_.buffers_updated;
    m.base_id = base.name;
    if (buffer.added() > base.added) {
      const std::string transitions = buffer.save_since(base.added);
      m.buffer_blob = agent_training::digest_of(transitions);
      name.name = agent_training::buffer_after(base.name, m.buffer_blob);
      if (held.count(name.name) == 0)
        send_string(u.worker, qdwire::agent_blob_t::KIND_TRANSITIONS, m.buffer_blob, transitions);
    } else {
      name.name = base.name;
    }
  } else {
    ++counts_.buffers_whole;
    const std::string bytes = buffer.save();
    name.name = agent_training::digest_of(bytes);
    m.buffer_blob = name.name;
    if (whole || held.count(name.name) == 0) send_string(u.worker, qdwire::agent_blob_t::KIND_BUFFER, name.name, bytes);
  }
  after_[static_cast<size_t>(job.agent)] = name;
  held.insert(name.name);

  m.utime = utime_now();
  m.run_id = run_id_;
  m.epoch = epoch_;
  m.unit_id = unit_id;
  m.generation = static_cast<int64_t>(generation_);
  m.agent = job.agent;
  write_agent_fields(work_->shape(), agent.hyperparameters(), m);
  m.steps = job.steps;
  m.key = static_cast<int64_t>(job.key);
  m.learner_digest = learner_digest;
  m.buffer_id = name.name;
  m.piece_bytes = max_bytes_;
  m.reply_address = routes_.reply_address_for(u.worker);
  const size_t size = static_cast<size_t>(m.getEncodedSize());
  queue(size, [this, worker = u.worker, m = std::move(m)]() mutable {
    routes_.bus_for(worker).publish_message(channels_.train(worker), std::move(m));
  });
  ++u.sends;
  ++counts_.units;
}

void FleetTraining::queue(size_t bytes, std::function<void()> publish) {
  reporter_.sent_work(bytes);
  counts_.bytes_sent += bytes;
  outbox_.push_back({bytes, std::move(publish)});
  if (!pacing_) drain();
}

void FleetTraining::drain() {
  size_t burst = 0;
  while (!outbox_.empty() && burst < kBurstBytes) {
    Outgoing o = std::move(outbox_.front());
    outbox_.pop_front();
    burst += o.bytes;
    o.publish();
  }
  pacing_ = !outbox_.empty();
  if (!pacing_) return;
  pace_timer_.expires_after(kBurstPeriod);
  pace_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) drain();
  });
}

void FleetTraining::compute_locally(uint64_t phase, const std::shared_ptr<TrainingWork>& work) {
  auto notify = [this, phase] {
    boost::asio::post(io_, [this, phase] {
      if (phase == phase_ && work_) check_complete();
    });
  };
  // The master's own share, from the back.
  for (int k; !stopping_ && (k = next_own_.fetch_sub(1)) >= 0;) {
    work->train_in_place(own_jobs_[static_cast<size_t>(k)]);
    ++by_master_;
    notify();
  }
  // Then backups of the workers' share, of what is not back yet.
  for (int k; !stopping_ && (k = next_backup_.fetch_sub(1)) >= 0;) {
    const int j = backup_jobs_[static_cast<size_t>(k)];
    if (work->done(j)) continue;
    std::string learner = work->train_copy(j);
    if (!learner.empty() && work->set_learner(j, std::move(learner))) {
      ++taken_over_;
      ++by_master_;
      notify();
    }
  }
}

void FleetTraining::on_result(const qdwire::train_result_t& r, size_t size, bool via_reply) {
  if (via_reply) routes_.heard_reply(r.worker_id);
  if (!well_formed(r)) return reporter_.reject("malformed train result");
  fleet_training::Unit* unit = unit_answered(r.worker_id, r.run_id, r.epoch, r.unit_id);
  if (unit == nullptr) return;
  fleet_training::Unit& u = *unit;
  reporter_.accepted_result(size);
  if (work_->done(u.job)) return;  // trained meanwhile
  if (r.status == qdwire::train_result_t::STATUS_BAD_UNIT)  // the master's threads train it
    return reporter_.warn("training:" + r.worker_id, "worker " + r.worker_id + " cannot train agents: " + r.error);
  if (r.status == qdwire::train_result_t::STATUS_STALE) {
    ++counts_.stale;
    for (const std::string& name : r.missing) held_[u.worker].erase(name);
    if (u.sends < 2) send(r.unit_id, true);  // stale twice: left to the master's threads
    return;
  }
  take_piece(u, r);
}

void FleetTraining::take_piece(fleet_training::Unit& u, const qdwire::train_result_t& r) {
  if (r.total != u.learner_size) return reporter_.reject("train result with a learner of another size");
  auto it = u.learners.find(r.learner_digest);
  if (it == u.learners.end()) {
    if (u.learners.size() >= kMaxAssemblies) return reporter_.reject("train result pieces of too many learners");
    it = u.learners.emplace(r.learner_digest, fleet_training::Assembly{}).first;
    it->second.bytes.assign(static_cast<size_t>(r.total), '\0');
  }
  fleet_training::Assembly& a = it->second;
  if (!a.offsets.insert(r.offset).second) return;  // a copy of a piece
  std::copy(r.bytes.begin(), r.bytes.end(), a.bytes.begin() + r.offset);
  a.received += r.n_bytes;
  if (a.received < r.total) return;
  const bool exact = a.received == r.total;
  std::string bytes = std::move(a.bytes);
  u.learners.erase(it);
  if (!exact || agent_training::digest_of(bytes) != r.learner_digest)
    return reporter_.reject("train result whose learner does not hash to its digest");
  // A learner of the agents' shape (else the master trains the agent).
  try {
    Agent probe(work_->shape(), work_->agent_of(u.job).hyperparameters(), 0);
    probe.load_learner(bytes);
  } catch (const std::exception&) {
    return reporter_.reject("train result with a learner of another shape");
  }
  if (!work_->set_learner(u.job, std::move(bytes))) return;
  ++counts_.by_workers;
  held_[u.worker].insert(r.learner_digest);
  check_complete();
}

void FleetTraining::check_complete() {
  if (!work_ || !work_->complete()) return;
  // The threads find nothing left to do (a copy in training stops within a few steps).
  join_threads();
  work_->apply();
  counts_.by_master += by_master_;
  counts_.taken_over += taken_over_;
  finish(counts_.seconds);
}

void FleetTraining::complete_now() {
  if (!work_) return;
  // The threads train what is left; then every job is done.
  join_threads();
  check_complete();
}

void FleetTraining::stop() {
  outbox_.clear();
  pace_timer_.cancel();
  pacing_ = false;
  stopping_ = true;
  join_threads();
  forget();
}

}  // namespace qdfleet
