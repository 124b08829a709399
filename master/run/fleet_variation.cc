#include "master/run/fleet_variation.h"

#include <algorithm>
#include <cmath>
#include <boost/asio/post.hpp>

#include "common/wire/variation_unit.h"

namespace qdfleet {

namespace {
// Most learner chunks one stale answer gets published again (about 4 MB): a worker that
// joins late catches up over a few generations instead of flooding the network at once.
constexpr int kMaxRepairChunks = 64;
// The workers' lease: children are compute alone, so their time is known from the master's
// own (a worker's CPU may be slower, hence the factor); the floor covers the first
// generation, before anything was measured. Not the scheduler's lease, which is sized for
// episodes (30 s in the robot configs) and would make every lost unit that long: its floor
// only when that is shorter than a second.
constexpr double kLeaseFactor = 3.0;
constexpr double kMaxLeaseFloorSeconds = 1.0;
}  // namespace

FleetVariation::FleetVariation(boost::asio::io_context& io, LcmBus& bus,
                               FleetRoutes& routes, const Channels& channels,
                               int64_t run_id, int32_t epoch, std::string task_config, int max_bytes, int threads,
                               double lease_floor_s, RunReporter& reporter)
    : FleetJob(io, routes, channels, run_id, epoch, max_bytes, threads, reporter, "variation result"),
      bus_(bus),
      task_config_(std::move(task_config)),
      lease_floor_s_(std::min(lease_floor_s, kMaxLeaseFloorSeconds)) {}

FleetVariation::~FleetVariation() { stop(); }

void FleetVariation::start(std::shared_ptr<PolicyGradientWork> work, uint64_t generation,
                           const std::vector<std::pair<std::string, int>>& workers, std::function<void()> done) {
  stop();
  const uint64_t phase = begin(std::move(work), generation, std::move(done));
  repaired_.clear();
  critics_repaired_.clear();
  const int n = work_->size();
  publish_learners();
  // The workers' share, from the front, in units that fit a datagram, about as much a
  // thread as the master's threads take of the rest from the back.
  int worker_threads = 0;
  for (const auto& w : workers) worker_threads += w.second;
  const int n_workers = worker_threads == 0 ? 0 : (n * worker_threads + worker_threads + threads_ - 1) / (worker_threads + threads_);
  if (n_workers > 0) {
    const int g = static_cast<int>(work_->parents().rows());
    const int fit = std::max(1, (max_bytes_ - variation_unit::overhead_bytes(task_config_.size())) /
                                    (4 * g + variation_unit::kBytesPerChild));
    const int per_unit = std::min({fit, variation_unit::kMaxCount, std::max(1, n_workers / worker_threads)});
    // Each worker gets units in turn, as many at a time as it has threads.
    std::vector<const std::string*> turns;
    for (int t = 0, more = 1; more; ++t) {
      more = 0;
      for (const auto& w : workers)
        if (t < w.second) {
          turns.push_back(&w.first);
          more = 1;
        }
    }
    size_t turn = 0;
    for (int first = 0; first < n_workers; first += per_unit, ++turn) {
      fleet_variation::Unit u;
      u.worker = *turns[turn % turns.size()];
      u.first = first;
      u.count = std::min(per_unit, n_workers - first);
      send(add_unit(u));
    }
  }
  workers_share_ = n_workers;
  next_own_ = n - 1;
  next_theirs_ = n_workers - 1;
  // The longest a worker thread should take for its units: each computes about
  // n_workers / worker_threads children, at the master's own pace.
  const double expected = worker_threads == 0 ? 0 : child_seconds_ * std::ceil(double(n_workers) / worker_threads);
  {
    std::lock_guard<std::mutex> lock(wait_mutex_);
    deadline_ = started_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(std::max(lease_floor_s_, kLeaseFactor * expected)));
  }
  own_ns_ = 0;
  own_children_ = 0;
  start_threads([this, phase, w = work_] { compute_locally(phase, w); });
}

void FleetVariation::compute_locally(uint64_t phase, const std::shared_ptr<const PolicyGradientWork>& work) {
  auto give = [&](int i) {
    Eigen::VectorXf child = work->compute(i);
    boost::asio::post(io_, [this, phase, i, child = std::move(child)] {
      if (phase == phase_ && work_) take(i, child, false);
    });
  };
  // The master's own share, from the back.
  for (int i; !stopping_ && (i = next_own_.fetch_sub(1)) >= workers_share_;) {
    const auto t0 = std::chrono::steady_clock::now();
    give(i);
    own_ns_ += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
    ++own_children_;
  }
  // The workers' share, once their lease has run out: what is not back by then.
  if (workers_share_ > 0) {
    std::unique_lock<std::mutex> lock(wait_mutex_);
    wait_cv_.wait_until(lock, deadline_, [this] { return stopping_.load() || std::chrono::steady_clock::now() >= deadline_; });
  }
  for (int i; !stopping_ && (i = next_theirs_.fetch_sub(1)) >= 0;)
    if (!work->has_child(i)) give(i);
}

void FleetVariation::stop_waiting() {
  {
    std::lock_guard<std::mutex> lock(wait_mutex_);
    deadline_ = std::chrono::steady_clock::now();
  }
  wait_cv_.notify_all();
}

void FleetVariation::take(int i, const Eigen::VectorXf& child, bool by_worker) {
  if (work_->has_child(i)) return;  // the first copy counts; the others are equal
  work_->set_child(i, child);
  ++(by_worker ? counts_.by_workers : counts_.by_master);
  if (!by_worker && i < workers_share_) ++counts_.taken_over;
  if (!work_->complete()) return;
  join();
  if (own_children_ > 0) child_seconds_ = 1e-9 * static_cast<double>(own_ns_) / static_cast<double>(own_children_);
  finish(counts_.seconds);
}

void FleetVariation::join() {
  {
    std::lock_guard<std::mutex> lock(wait_mutex_);
    stopping_ = true;
  }
  wait_cv_.notify_all();
  join_threads();
}

void FleetVariation::stop() {
  join();
  forget();
}

void FleetVariation::publish(const qdwire::learner_chunk_t& chunk) {
  reporter_.sent_work(static_cast<size_t>(chunk.getEncodedSize()));
  bus_.publish_message(channels_.learner(), chunk);
}

int FleetVariation::publish_critic(int learner) {
  const Eigen::VectorXf& q1 = work_->learners()[static_cast<size_t>(learner)]->critic1();
  const std::vector<qdwire::learner_chunk_t> chunks =
      critic_chunks(run_id_, epoch_, static_cast<int64_t>(generation_), learner, q1.data(), q1.size(), max_bytes_);
  for (const qdwire::learner_chunk_t& c : chunks) publish(c);
  return static_cast<int>(chunks.size());
}

int FleetVariation::publish_observations(int64_t first, int64_t count) {
  const ReplayBuffer& b = work_->buffer();
  const std::vector<qdwire::learner_chunk_t> chunks =
      observation_chunks(run_id_, epoch_, static_cast<int64_t>(generation_), b.capacity(), b.obs_dim(), first, count,
                         [&b](int64_t index) { return b.observation(index % b.capacity()); }, max_bytes_);
  for (const qdwire::learner_chunk_t& c : chunks) publish(c);
  return static_cast<int>(chunks.size());
}

void FleetVariation::publish_learners() {
  for (size_t l = 0; l < work_->learners().size(); ++l) publish_critic(static_cast<int>(l));
  const ReplayBuffer& b = work_->buffer();
  // A resumed master does not know what its workers hold: they say what they lack.
  if (published_ < 0) published_ = epoch_ > 0 ? b.added() : 0;
  const int64_t from = std::max(published_, b.added() - b.capacity());
  publish_observations(from, b.added() - from);
  published_ = b.added();
}

void FleetVariation::send(int64_t unit_id) {
  fleet_variation::Unit& u = units_.at(unit_id);
  const Td3Settings& s = work_->learners().front()->settings();
  const ReplayBuffer& b = work_->buffer();
  qdwire::variation_unit_t m{};
  m.utime = utime_now();
  m.run_id = run_id_;
  m.epoch = epoch_;
  m.unit_id = unit_id;
  m.generation = static_cast<int64_t>(generation_);
  m.task_config.assign(task_config_.begin(), task_config_.end());
  m.task_config_size = static_cast<int32_t>(m.task_config.size());
  m.critic_hidden.assign(s.critic_hidden.begin(), s.critic_hidden.end());
  m.n_critic_hidden = static_cast<int32_t>(m.critic_hidden.size());
  m.steps = static_cast<int32_t>(work_->settings().pg_training_steps());
  m.learning_rate = work_->settings().pg_learning_rate();
  m.batch_size = s.batch_size;
  m.buffer_added = b.added();
  m.buffer_capacity = b.capacity();
  const int g = static_cast<int>(work_->parents().rows());
  m.genotype_dim = g;
  m.count = u.count;
  for (int i = u.first; i < u.first + u.count; ++i) {
    m.learner.push_back(static_cast<int8_t>(work_->job(i).learner));
    m.key.push_back(static_cast<int64_t>(work_->job(i).key));
    m.parents.insert(m.parents.end(), work_->parents().col(i).data(), work_->parents().col(i).data() + g);
  }
  m.n_parent_values = static_cast<int32_t>(m.parents.size());
  m.reply_address = routes_.reply_address_for(u.worker);
  reporter_.sent_work(static_cast<size_t>(m.getEncodedSize()));
  routes_.bus_for(u.worker).publish_message(channels_.variation(u.worker), m);
  ++u.sends;
  ++counts_.units;
}

void FleetVariation::on_result(const qdwire::variation_result_t& r, size_t size, bool via_reply) {
  if (via_reply) routes_.heard_reply(r.worker_id);
  const fleet_variation::Unit* unit = unit_answered(r.worker_id, r.run_id, r.epoch, r.unit_id);
  if (unit == nullptr) return;
  const fleet_variation::Unit u = *unit;  // taking a child may end the generation, and its units
  if (r.status == qdwire::variation_result_t::STATUS_BAD_UNIT) {
    // The master computes them; the worker says why (an old build, a task it lacks).
    reporter_.warn("variation:" + r.worker_id,
                   "worker " + r.worker_id + " cannot compute policy-gradient children: " + r.error);
    stop_waiting();
    return;
  }
  if (!result_fits(r, u.count, static_cast<int>(work_->parents().rows())))
    return reporter_.reject("variation result with wrong sizes or non-finite values");
  reporter_.accepted_result(size);
  if (r.status == qdwire::variation_result_t::STATUS_STALE) {
    ++counts_.stale;
    repair(r);
    if (u.sends < 2) send(r.unit_id);
    else stop_waiting();  // stale twice: the master computes them
    return;
  }
  const int g = r.genotype_dim;
  // Any child may be the last one missing: it ends the generation (work_ gone) and may start
  // the next (a new phase); the rest of this answer is then of no use.
  const uint64_t phase = phase_;
  for (int k = 0; k < u.count && work_ && phase_ == phase; ++k)
    take(u.first + k, Eigen::Map<const Eigen::VectorXf>(r.children.data() + static_cast<size_t>(k) * g, g), true);
}

void FleetVariation::repair(const qdwire::variation_result_t& stale) {
  int budget = kMaxRepairChunks;
  for (int8_t l : stale.missing_critics)
    if (static_cast<size_t>(l) < work_->learners().size() && critics_repaired_.insert(l).second) {
      const int n = publish_critic(l);
      counts_.republished += static_cast<uint64_t>(n);
      budget -= n;
    }
  const ReplayBuffer& b = work_->buffer();
  const int64_t oldest = std::max<int64_t>(0, b.added() - b.capacity());
  for (int i = 0; i < stale.n_missing && budget > 0; ++i) {
    const int64_t first = std::max(stale.missing_first[i], oldest);
    const int64_t end = std::min({stale.missing_first[i] + stale.missing_count[i], b.added(),
                                  first + budget * observation_chunk_rows(b.obs_dim(), max_bytes_)});
    if (first >= end || !repaired_.emplace(first, end).second) continue;
    const int n = publish_observations(first, end - first);
    counts_.republished += static_cast<uint64_t>(n);
    budget -= n;
  }
}

}  // namespace qdfleet
