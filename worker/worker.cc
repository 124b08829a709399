#include "worker/worker.h"

#include <unistd.h>

#include <boost/asio/post.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "common/config_error.h"
#include "common/spin_wait.h"
#include "common/learning/policy_improvement.h"
#include "common/tasks/task_spec.h"
#include "common/tasks/task_table.h"
#include "common/wire/own_address.h"
#include "common/wire/agent_training.h"
#include "common/wire/variation_unit.h"
#include "common/wire/work_unit.h"
#include "proto/config.pb.h"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/train_result_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"
#include "worker/evaluators/cuda_evaluator.h"
#include "worker/evaluators/evaluator_registry.h"
#include "worker/evaluators/null_evaluator.h"
#include "worker/evaluators/external_evaluator.h"

namespace qdfleet {

namespace {
// A unit whose parents the master no longer has for anyone: its generation is complete.
struct LateUnit {};
// How long a unit waits for an announcement it is ahead of before asking for its parents.
constexpr auto kAheadWait = std::chrono::milliseconds(50);

std::string hostname() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}
}  // namespace

std::string default_worker_id() { return hostname() + "-" + std::to_string(getpid()); }

Worker::Worker(boost::asio::io_context& io, LcmBus& bus, WorkerOptions options)
    : io_(io),
      bus_(bus),
      options_(std::move(options)),
      channels_(options_.channel_prefix),
      host_(hostname()),
      heartbeat_timer_(io),
      idle_timer_(io),
      agents_(options_.agent_cache_bytes),
      parents_(options_.parent_cache_bytes) {
  if (options_.threads < 0 || evaluating_threads() < 1) throw std::invalid_argument("worker needs at least one thread");
  if (options_.id.empty()) throw std::invalid_argument("worker id must not be empty");
  if (options_.slots_per_thread < 1) options_.slots_per_thread = 1;
  for (const TaskRow& row : task_table()) {
    config::TaskConfig task;
    task.set_name(row.name);
    if (!options_.cuda || cuda_kernel_missing(task).empty()) served_tasks_.push_back(task_key(row));
  }
  if (!options_.cuda)
    for (const std::string& key : external_task_keys()) served_tasks_.push_back(key);
}

Worker::~Worker() { stop(); }

void Worker::start() {
  subscribe_work(bus_);
  if (options_.own_address) own_address_ = qdfleet::own_address(bus_.url(), channels_.prefix + "/worker/" + options_.id);
  if (!own_address_.empty()) {
    try {
      own_bus_ = bus_.companion(url_at(bus_.url(), own_address_), LcmBus::Mode::kReceive);
    } catch (const std::runtime_error& e) {
      // LCM's self test (it must hear its own message) fails where a firewall drops the
      // address: the shared group still works.
      log_warning("own-address", "cannot hear units on its own address " + own_address_ + " (" + e.what() +
                                     "; a firewall?): on the shared group only");
      own_address_.clear();
    }
  }
  if (own_bus_) {
    subscribe_work(*own_bus_);
    subscribe_variation(*own_bus_);
    subscribe_parents(*own_bus_);  // the parents it asked for come there
    own_bus_->start();
  }
  bus_.subscribe_message<qdwire::master_status_t>(
      channels_.status(), [this](qdwire::master_status_t& s, size_t) { on_status(s); },
      [this](const uint8_t* d, size_t n) { on_malformed_status(d, n); });
  bus_.subscribe_message<qdwire::learner_chunk_t>(
      channels_.learner(), [this](qdwire::learner_chunk_t& c, size_t) { on_learner(c); },
      [this](const uint8_t*, size_t) { refuse("learner", "a learner chunk (undecodable)"); });
  subscribe_parents(bus_);
  subscribe_variation(bus_);
  // Where the masters of other prefixes are, to say so when none is heard on its own (their
  // messages are not this fleet's: never read, never counted as HMAC rejects).
  bus_.subscribe_channel_names(".*/STATUS", [this](const std::string& channel) {
    if (channel != channels_.status())
      other_prefixes_[Channels::prefix_of(channel)] = std::chrono::steady_clock::now();
  });
  last_status_ = std::chrono::steady_clock::now();
  warnings_.set_quiet(options_.quiet);
  for (int i = 0; i < options_.threads; ++i) pool_.emplace_back([this] { thread_main(); });
  // Announce once the io loop runs: on memq a message published before the master has
  // subscribed is dropped, and this costs nothing on udpm.
  boost::asio::post(io_, [this] {
    send_heartbeat();
    send_request();
  });
  schedule_heartbeat();
}

void Worker::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && pool_.empty()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  parents_.stop();
  // A hung unit would keep the join below waiting for ever (a SIGTERM'd worker that never
  // ends): the hung-unit rule still holds while the pool finishes its units.
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (running_.empty()) break;
    }
    check_hung_units();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (auto& t : pool_) t.join();
  pool_.clear();
  heartbeat_timer_.cancel();
  idle_timer_.cancel();
  if (own_bus_) own_bus_->stop();
  std::lock_guard<std::mutex> lock(reply_mutex_);
  for (auto& [address, bus] : reply_buses_)
    if (bus) bus->stop();
}

Worker::Credit Worker::credit() {
  std::lock_guard<std::mutex> lock(mutex_);
  const int held = static_cast<int>(queue_.size()) + running_units_;
  reported_seq_ = last_seq_;
  return {std::max(0, evaluating_threads() * options_.slots_per_thread - held), seq_run_id_, seq_epoch_, last_seq_,
          request_address_};
}

void Worker::subscribe_work(LcmBus& bus) {
  bus.subscribe_message<qdwire::eval_batch_t>(
      channels_.work(options_.id), [this](qdwire::eval_batch_t& unit, size_t n) { on_work(unit, n); },
      [this](const uint8_t*, size_t n) {
        work_bytes_received_ += static_cast<int64_t>(n);
        refuse("unit", "a malformed work unit");
      });
}

void Worker::subscribe_variation(LcmBus& bus) {
  bus.subscribe_message<qdwire::variation_unit_t>(
      channels_.variation(options_.id), [this](qdwire::variation_unit_t& unit, size_t) { on_variation(unit); },
      [this](const uint8_t*, size_t) { refuse("unit", "a malformed variation unit"); });
  bus.subscribe_message<qdwire::agent_blob_t>(
      channels_.agent(options_.id), [this](qdwire::agent_blob_t& piece, size_t) { on_agent_piece(piece); },
      [this](const uint8_t*, size_t) { refuse("agent", "an agent piece (undecodable)"); });
  bus.subscribe_message<qdwire::train_unit_t>(
      channels_.train(options_.id), [this](qdwire::train_unit_t& unit, size_t) { on_train(unit); },
      [this](const uint8_t*, size_t) { refuse("unit", "a malformed train unit"); });
}

void Worker::subscribe_parents(LcmBus& bus) {
  bus.subscribe_message<qdwire::parent_genotypes_t>(
      channels_.parents(), [this](qdwire::parent_genotypes_t& m, size_t n) { on_parents(m, n); },
      [this](const uint8_t*, size_t n) {
        parent_bytes_received_ += static_cast<int64_t>(n);
        reject_parents();
      });
}

void Worker::on_work(qdwire::eval_batch_t& unit, size_t size) {
  work_bytes_received_ += static_cast<int64_t>(size);
  if (!well_formed(unit)) return refuse("unit", "a malformed work unit");
  open_reply_bus(unit.reply_address);
  {
    // Counted under the lock with the queue, so a request's (free_slots, units_received)
    // pair is always consistent.
    std::lock_guard<std::mutex> lock(mutex_);
    ++units_received_;
    // A resumed master keeps its run id and numbers its units from 1 again in a new epoch.
    if (unit.run_id != seq_run_id_ || unit.epoch > seq_epoch_) {
      seq_run_id_ = unit.run_id;
      seq_epoch_ = unit.epoch;
      last_seq_ = 0;
      reported_seq_ = 0;
    }
    if (unit.epoch == seq_epoch_) {
      last_seq_ = std::max(last_seq_, unit.worker_seq);
      request_address_ = unit.reply_address;
    }
    queue_.push_back(std::move(unit));
    work_posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_one();
  // Acknowledge at once: the master then knows this unit arrived (credits, and whether a
  // crash while holding it says something about the unit).
  send_request();
}

void Worker::open_reply_bus(const std::string& address) {
  if (address.empty() || !options_.own_address) return;
  std::lock_guard<std::mutex> lock(reply_mutex_);
  if (reply_buses_.count(address) > 0 || reply_buses_.size() >= kMaxReplyBuses) return;
  std::unique_ptr<LcmBus>& bus = reply_buses_[address];
  const std::string url = url_at(bus_.url(), address);  // "" on memq: one process, no addresses
  if (url.empty()) return;
  try {
    bus = bus_.companion(url, LcmBus::Mode::kSendOnly);
  } catch (const std::runtime_error& e) {
    log_warning("reply-address", "cannot send to the reply address " + address + " (" + e.what() +
                                     "): answering on the shared group");
  }
}

LcmBus& Worker::answer_bus(const std::string& address) {
  if (address.empty()) return bus_;
  std::lock_guard<std::mutex> lock(reply_mutex_);
  const auto it = reply_buses_.find(address);
  if (it == reply_buses_.end() || !it->second) return bus_;
  ++replies_sent_;
  return *it->second;
}

void Worker::on_malformed_status(const uint8_t* data, size_t size) {
  qdwire::master_status_t status;
  if (!bus_.has_auth() && signed_message(data, size, status))
    warnings_.set("signed", "the master signs its messages (--key-file) but this worker has no "
                            "key: give it the master's --key-file");
}

void Worker::on_status(const qdwire::master_status_t& status) {
  const auto now = std::chrono::steady_clock::now();
  last_status_ = now;
  if (!status.done) {
    // Two runs on one prefix: both masters hand this worker units.
    if (status.run_id != last_run_id_ && last_run_id_ != 0 &&
        std::chrono::duration<double>(now - last_run_seen_).count() < 3.0)
      warnings_.set("two-masters", "two masters (runs " + std::to_string(last_run_id_) + " and " +
                                       std::to_string(status.run_id) + ") publish on prefix " +
                                       channels_.prefix + ": give one its own channel_prefix");
    last_run_id_ = status.run_id;
    last_run_seen_ = now;
    status_run_id_ = status.run_id;
    status_epoch_ = status.epoch;
  }
  if (status.run_id != announced_run_id_ && !status.done) {
    // A master we have not talked to yet (new or restarted): announce at once instead of
    // at the next heartbeat.
    announced_run_id_ = status.run_id;
    send_heartbeat();
    send_request();
  }
  // Only a completed run sends the workers home: an interrupted one will be resumed.
  if (status.state == qdwire::master_status_t::STATE_COMPLETED && options_.exit_on_done &&
      status.run_id != done_run_id_) {
    done_run_id_ = status.run_id;
    if (on_done) on_done();
  }
}

bool Worker::nothing_queued() const {
  return queue_.empty() && variation_queue_.empty() && train_queue_.empty();
}

void Worker::thread_main() {
  EvaluatorSlot slot;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (options_.spin_us > 0 && nothing_queued() && !stopping_) {
      const uint64_t seen = work_posted_.load(std::memory_order_acquire);
      lock.unlock();
      spin_until_changed(work_posted_, seen, options_.spin_us);
      lock.lock();
    }
    cv_.wait(lock, [this] { return stopping_ || !nothing_queued(); });
    if (stopping_) return;
    serve_queued(lock, slot);
  }
}

bool Worker::evaluate_queued() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (stopping_ || nothing_queued()) return false;
  const auto t0 = std::chrono::steady_clock::now();
  serve_queued(lock, io_slot_);
  io_thread_us_ += std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

void Worker::serve_queued(std::unique_lock<std::mutex>& lock, EvaluatorSlot& slot) {
  // Runs the front of `queue` with the lock released.
  auto run_front = [&lock](auto& queue, auto run) {
    const auto unit = std::move(queue.front());
    queue.pop_front();
    lock.unlock();
    run(unit);
    lock.lock();
  };
  // The master waits for children before it can evaluate anything: they go first.
  if (!variation_queue_.empty())
    return run_front(variation_queue_, [this](const qdwire::variation_unit_t& u) { vary_unit(u); });
  // In a PBT run's training phase nothing else is out.
  if (!train_queue_.empty()) return run_front(train_queue_, [this](const qdwire::train_unit_t& u) { train_unit(u); });
  const qdwire::eval_batch_t unit = std::move(queue_.front());
  queue_.pop_front();
  ++running_units_;
  Running& running = running_[std::this_thread::get_id()];
  running.since = std::chrono::steady_clock::now();
  running.unit.run_id = unit.run_id;
  running.unit.epoch = unit.epoch;
  running.unit.unit_id = unit.unit_id;
  running.unit.reply_address = unit.reply_address;
  const bool unreported = unit.worker_seq > reported_seq_;
  lock.unlock();
  // The master must know a unit arrived before it runs: should the task kill this process,
  // the unit's attempt is then spent (a poison unit is quarantined), not taken for lost.
  // on_work acknowledges every unit, but a free thread may take it before that.
  if (unreported) send_request();
  evaluate_unit(unit, slot.task, slot.evaluator);
  lock.lock();
  --running_units_;
  running_.erase(std::this_thread::get_id());
  lock.unlock();
  send_request();
  boost::asio::post(io_, [this] { start_idle_requests(); });
  lock.lock();
}

void Worker::start_idle_requests() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
  }
  idle_backoff_s_ = 0.01;
  schedule_idle_request();
}

void Worker::schedule_idle_request() {
  idle_timer_.expires_after(std::chrono::microseconds(static_cast<int64_t>(idle_backoff_s_ * 1e6)));
  idle_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_ || running_units_ > 0 || !queue_.empty()) return;  // busy: it will ask
    }
    send_request();
    idle_backoff_s_ *= 2;
    if (idle_backoff_s_ < options_.heartbeat_period_s) schedule_idle_request();
  });
}

void Worker::evaluate_unit(const qdwire::eval_batch_t& unit, std::string& last_task,
                           std::unique_ptr<Evaluator>& evaluator) {
  const auto t0 = std::chrono::steady_clock::now();
  WorkResult answer(unit, options_.id);
  qdwire::eval_result_t& result = answer.message();
  std::vector<qdwire::trajectory_chunk_t> chunks;
  try {
    // The task travels with every unit; rebuild the evaluator only when it changes.
    std::string task_bytes(unit.task_config.begin(), unit.task_config.end());
    if (!evaluator || task_bytes != last_task) {
      config::TaskConfig task;
      if (!task.ParseFromString(task_bytes)) throw ConfigError("undecodable task config");
      evaluator = options_.null_evaluator ? make_null_evaluator(task)
                  : options_.cuda         ? make_cuda_evaluator(task)
                                          : make_evaluator(task);
      last_task = task_bytes;
    }
    if (unit.genotype_dim != evaluator->genotype_dim())
      throw ConfigError("genotype_dim " + std::to_string(unit.genotype_dim) + " != task's " +
                        std::to_string(evaluator->genotype_dim()));
    const int n = unit.count;
    const int dd = evaluator->descriptor_dim();
    answer.resize(n, dd);
    const bool record = unit.trajectory_chunk_rows > 0;
    const TrajectoryShape shape = evaluator->trajectory_shape();
    if (record && shape.empty()) {
      config::TaskConfig task;
      task.ParseFromString(last_task);
      throw ConfigError("the unit asks for trajectories and task '" + task.name() +
                        "' is not a Markov decision process");
    }
    std::vector<float> rows;
    // Step counts go back for every unit of a task with episodes (the master's budget).
    const bool counted = record || evaluator->runs_episodes();
    std::vector<int32_t> steps(counted ? n : 0);
    std::vector<uint8_t> terminated(record ? n : 0);
    // Isoline children (and parents rebuilt from recipes) are clipped to the task's bounds,
    // the master's exactly.
    struct Bounds {
      std::string task;
      std::vector<float> lower, upper;
    };
    thread_local Bounds bounds;
    if ((has_isoline_children(unit) || unit.n_parent_refs > 0) && bounds.task != last_task) {
      config::TaskConfig task;
      task.ParseFromString(last_task);
      const TaskSpec spec = make_task_spec(task);
      bounds.lower.assign(spec.genotype_lower.data(), spec.genotype_lower.data() + spec.genotype_lower.size());
      bounds.upper.assign(spec.genotype_upper.data(), spec.genotype_upper.data() + spec.genotype_upper.size());
      bounds.task = last_task;
      parents_.set_bounds(bounds.lower, bounds.upper);
    }
    auto lap = std::chrono::steady_clock::now();
    // The time since the last lap, to `total` (variation or evaluation).
    auto count_lap = [&lap](std::atomic<int64_t>& total) {
      const auto now = std::chrono::steady_clock::now();
      total += std::chrono::duration_cast<std::chrono::microseconds>(now - lap).count();
      lap = now;
    };
    const auto* null = options_.null_recipes ? dynamic_cast<const NullEvaluator*>(evaluator.get()) : nullptr;
    if (null != nullptr) {
      // The master's capacity alone: each candidate's pseudo-result from its recipe, nothing
      // rebuilt and no parent needed.
      const std::vector<uint64_t> digests = base_digests(unit);
      std::vector<uint64_t> identities(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) identities[i] = recipe_identity(unit, digests, i);
      null->evaluate_identities(identities.data(), n, result.fitness.data(), result.descriptors.data(),
                                reinterpret_cast<uint8_t*>(result.valid.data()), counted ? steps.data() : nullptr);
      count_lap(evaluation_us_);
    } else {
      const std::vector<ParentCache::Genotype> held =
          unit.n_parent_refs > 0 ? unit_parents(unit, bounds.lower.data(), bounds.upper.data())
                                 : std::vector<ParentCache::Genotype>{};
      std::vector<const float*> parents;
      for (const ParentCache::Genotype& p : held) parents.push_back(p->data());
      // Rebuild the genotypes (bases plus ES noise) a chunk at a time, so a unit of many ES
      // samples of a large policy never needs all of them in memory at once.
      const size_t g = static_cast<size_t>(unit.genotype_dim);
      const int chunk = static_cast<int>(std::max<size_t>(1, (size_t{4} << 20) / std::max<size_t>(1, 4 * g)));
      std::vector<float> genotypes(static_cast<size_t>(std::min(n, chunk)) * g);
      for (int first = 0; first < n; first += chunk) {
        const int m = std::min(chunk, n - first);
        rebuild_genotypes(unit, first, m, genotypes.data(), parents, bounds.lower.data(), bounds.upper.data());
        count_lap(variation_us_);
        double* fitness = result.fitness.data() + first;
        double* descriptors = result.descriptors.data() + static_cast<size_t>(first) * dd;
        uint8_t* valid = reinterpret_cast<uint8_t*>(result.valid.data()) + first;
        if (record)
          evaluator->evaluate_recording(genotypes.data(), m, unit.episode_seeds.data() + first,
                                        unit.n_exploration > 0 ? unit.exploration.data() + first : nullptr, fitness,
                                        descriptors, valid, rows, steps.data() + first,
                                        terminated.data() + first);
        else
          evaluator->evaluate(genotypes.data(), m, unit.episode_seeds.data() + first, fitness,
                              descriptors, valid, counted ? steps.data() + first : nullptr);
        count_lap(evaluation_us_);
      }
    }
    // A candidate whose fitness or descriptor is not finite is invalid, whatever the task
    // said: the master refuses a result claiming a valid non-finite value (a forgery).
    const int width = shape.row_width();
    size_t row = 0;  // start of candidate i's rows in the stream
    for (int i = 0; i < n; ++i) {
      const size_t own = record && steps[i] > 0 ? static_cast<size_t>(steps[i] + 1) * width : 0;
      if (result.valid[i] && !evaluation_finite(result, i)) {
        result.valid[i] = 0;
        result.fitness[i] = 0;
        for (int k = 0; k < dd; ++k) result.descriptors[i * dd + k] = 0;
        if (counted) steps[i] = 0;
        if (record) {  // and its trajectory goes too
          rows.erase(rows.begin() + static_cast<std::ptrdiff_t>(row),
                     rows.begin() + static_cast<std::ptrdiff_t>(row + own));
          terminated[i] = 0;
          continue;
        }
      }
      row += own;
    }
    if (record)
      chunks = make_trajectory_chunks(result, steps, terminated, shape, rows, unit.trajectory_chunk_rows);
    else if (counted)
      set_steps(result, steps);
    evaluations_done_ += n;
  } catch (const LateUnit&) {
    // Its generation is complete: the master would drop the answer.
    ++late_units_;
    return;
  } catch (const std::exception& e) {
    answer.fail(dynamic_cast<const ConfigError*>(&e) != nullptr, e.what());
    chunks.clear();
  }
  if (result.status != qdwire::eval_result_t::STATUS_OK)
    log_warning("eval", "cannot evaluate unit " + std::to_string(unit.unit_id) + ": " + result.error);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.eval_seconds = seconds;
  busy_us_ += static_cast<int64_t>(seconds * 1e6);
  ++units_done_;
  // The chunks first: the master completes the unit when the result finds them there.
  LcmBus& reply = answer_bus(unit.reply_address);
  for (qdwire::trajectory_chunk_t& c : chunks) reply.publish_message(channels_.trajectory(), std::move(c));
  reply.publish_message(channels_.result(), std::move(result));
}

void Worker::log_warning(const std::string& key, const std::string& text) {
  if (options_.quiet) return;
  std::lock_guard<std::mutex> lock(log_mutex_);
  log_.warn(key, "worker " + options_.id + ": " + text);
}

void Worker::on_learner(const qdwire::learner_chunk_t& chunk) {
  std::string refused;
  {
    std::unique_lock<std::shared_mutex> lock(replica_mutex_);
    refused = replica_.add(chunk);
  }
  if (!refused.empty()) refuse("learner", "a learner chunk (" + refused + ")");
}

void Worker::on_variation(qdwire::variation_unit_t& unit) {
  if (!well_formed(unit)) return refuse("unit", "a malformed variation unit");
  open_reply_bus(unit.reply_address);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    variation_queue_.push_back(std::move(unit));
    work_posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_one();
}

namespace {

// An answer to `unit` from `worker_id` with no children yet.
qdwire::variation_result_t answer_to(const qdwire::variation_unit_t& unit, const std::string& worker_id,
                                     int32_t status) {
  qdwire::variation_result_t r{};
  r.run_id = unit.run_id;
  r.epoch = unit.epoch;
  r.unit_id = unit.unit_id;
  r.worker_id = worker_id;
  r.genotype_dim = unit.genotype_dim;
  r.status = status;
  return r;
}

}  // namespace

void Worker::vary_unit(const qdwire::variation_unit_t& unit) {
  const auto t0 = std::chrono::steady_clock::now();
  qdwire::variation_result_t r = answer_to(unit, options_.id, qdwire::variation_result_t::STATUS_OK);
  try {
    config::TaskConfig task;
    if (!task.ParseFromArray(unit.task_config.data(), unit.task_config_size))
      throw ConfigError("undecodable task config");
    const TaskSpec spec = make_task_spec(task);
    if (!spec.is_mdp() || spec.genotype_dim != unit.genotype_dim)
      throw ConfigError("the unit's genotypes are not policies of task '" + spec.name + "'");
    const TaskSpec::Mdp& mdp = spec.mdp;
    const nn::Mlp<float> policy_net = policy_network(mdp.obs_dim, mdp.policy_hidden, mdp.action_dim);
    const nn::Mlp<float> critic_net = critic_network(
        mdp.obs_dim, mdp.action_dim, std::vector<int>(unit.critic_hidden.begin(), unit.critic_hidden.end()));
    if (unit.buffer_capacity > LearnerReplica::kMaxObservationFloats / mdp.obs_dim)
      throw ConfigError("a replay buffer of " + std::to_string(unit.buffer_capacity) +
                        " transitions is more than a worker replicates (" +
                        std::to_string(LearnerReplica::kMaxObservationFloats) + " floats of observations)");
    const std::vector<int> learners(unit.learner.begin(), unit.learner.end());
    std::shared_lock<std::shared_mutex> lock(replica_mutex_);
    const LearnerReplica::Missing missing =
        replica_.missing(unit.run_id, unit.generation, learners, unit.buffer_added, unit.buffer_capacity,
                         variation_unit::kMaxMissingRanges);
    if (!missing.empty()) {
      r.status = qdwire::variation_result_t::STATUS_STALE;
      for (const auto& [first, count] : missing.observations) {
        r.missing_first.push_back(first);
        r.missing_count.push_back(count);
      }
      r.n_missing = static_cast<int32_t>(r.missing_first.size());
      r.missing_critics.assign(missing.critics.begin(), missing.critics.end());
      r.n_missing_critics = static_cast<int32_t>(r.missing_critics.size());
      ++variation_stale_;
    } else {
      if (replica_.width() != mdp.obs_dim) throw ConfigError("the learners' observations are not the task's");
      for (int l : learners)
        if (replica_.critic_size(l) != critic_net.parameter_count())
          throw ConfigError("the learners' critics are not of the unit's shape");
      PolicyImprovement p{&policy_net, &critic_net, nullptr, unit.steps, unit.learning_rate, unit.batch_size,
                          std::min(unit.buffer_added, unit.buffer_capacity),
                          [this](int64_t slot) { return replica_.observation(slot); }};
      const int g = unit.genotype_dim;
      r.children.resize(static_cast<size_t>(unit.count) * g);
      for (int i = 0; i < unit.count; ++i) {
        p.critic = replica_.critic(unit.learner[i]);
        const Eigen::VectorXf parent = Eigen::Map<const Eigen::VectorXf>(unit.parents.data() + static_cast<size_t>(i) * g, g);
        const Eigen::VectorXf child = improve_policy(p, parent, static_cast<uint64_t>(unit.key[i]));
        std::copy_n(child.data(), g, r.children.begin() + static_cast<std::ptrdiff_t>(i) * g);
      }
      r.count = unit.count;
      r.n_child_values = static_cast<int32_t>(r.children.size());
      children_computed_ += unit.count;
    }
  } catch (const std::exception& e) {
    r = answer_to(unit, options_.id, qdwire::variation_result_t::STATUS_BAD_UNIT);
    r.error = e.what();
    log_warning("variation", "cannot vary unit " + std::to_string(unit.unit_id) + ": " + r.error);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.seconds = seconds;
  r.utime = utime_now();
  busy_us_ += static_cast<int64_t>(seconds * 1e6);
  answer_bus(unit.reply_address).publish_message(channels_.variation_result(), r);
}

void Worker::on_agent_piece(const qdwire::agent_blob_t& piece) {
  if (!well_formed(piece)) return refuse("agent", "an agent piece (malformed)");
  const std::string refused = agents_.add(piece);
  if (!refused.empty()) refuse("agent", "an agent piece (" + refused + ")");
}

void Worker::on_train(qdwire::train_unit_t& unit) {
  if (!well_formed(unit)) return refuse("unit", "a malformed train unit");
  open_reply_bus(unit.reply_address);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    train_queue_.push_back(std::move(unit));
    work_posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_one();
}

void Worker::train_unit(const qdwire::train_unit_t& unit) {
  const auto t0 = std::chrono::steady_clock::now();
  qdwire::train_result_t r{};
  r.run_id = unit.run_id;
  r.epoch = unit.epoch;
  r.unit_id = unit.unit_id;
  r.worker_id = options_.id;
  std::vector<qdwire::train_result_t> answers;
  try {
    AgentHost::Trained trained = agents_.train(unit);
    if (!trained.missing.empty()) {
      r.status = qdwire::train_result_t::STATUS_STALE;
      trained.missing.resize(std::min<size_t>(trained.missing.size(), agent_training::kMaxMissing));
      r.missing = std::move(trained.missing);
      r.n_missing = static_cast<int32_t>(r.missing.size());
      ++train_stale_;
      answers.push_back(std::move(r));
    } else {
      // The trained learner in pieces, each a whole answer.
      r.status = qdwire::train_result_t::STATUS_OK;
      r.learner_digest = trained.digest;
      answers = cut_into_pieces(r, trained.learner, unit.piece_bytes);
      ++agents_trained_;
    }
  } catch (const std::exception& e) {
    r.status = qdwire::train_result_t::STATUS_BAD_UNIT;
    r.error = e.what();
    log_warning("train", "cannot train agent " + std::to_string(unit.agent) + ": " + r.error);
    answers.push_back(std::move(r));
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  busy_us_ += static_cast<int64_t>(seconds * 1e6);
  LcmBus& bus = answer_bus(unit.reply_address);
  for (qdwire::train_result_t& a : answers) {
    a.utime = utime_now();
    a.seconds = seconds;
    bus.publish_message(channels_.train_result(), std::move(a));
  }
}

namespace {
// Most elites one request asks for, and most bytes of genotypes (the rest at its next
// request): a worker slow to read its socket must not be sent more than its buffer holds.
constexpr size_t kMaxMissingAsked = 256;
constexpr size_t kMaxMissingBytesAsked = size_t{1} << 20;
}  // namespace

void Worker::refuse(const std::string& key, const std::string& what) {
  ++units_rejected_;
  log_warning(key, "rejected " + what);
}

void Worker::reject_parents() {
  ++parents_rejected_;
  log_warning("parents", "rejected a malformed parent announcement");
}

void Worker::on_parents(const qdwire::parent_genotypes_t& m, size_t size) {
  parent_bytes_received_ += static_cast<int64_t>(size);
  if (options_.null_recipes) return;  // it needs no parent
  bool ok = m.genotype_dim > 0 && m.count >= 0 && m.n_recipes >= 0 &&
            m.n_values == static_cast<int64_t>(m.count) * m.genotype_dim;
  for (int i = 0; ok && i < m.count; ++i) ok = m.elite[i] > 0;
  for (int k = 0; ok && k < m.n_values; ++k) ok = std::isfinite(m.values[k]);
  for (int r = 0; ok && r < m.n_recipes; ++r)
    ok = std::isfinite(m.recipe_iso_sigma[r]) && std::isfinite(m.recipe_line_sigma[r]) && m.recipe_elite[r] > 0;
  if (!ok) return reject_parents();
  {
    // The run whose units it holds, or the one the master's STATUS names (or, before it has
    // heard of any, the first it hears of): a worker that gets its first unit generations
    // into the run must hold what was announced before it. An announcement of another run
    // (late, or forged) must not displace its parents.
    std::lock_guard<std::mutex> lock(mutex_);
    const bool units_run = m.run_id == seq_run_id_ && m.epoch == seq_epoch_;
    const bool status_run = m.run_id == status_run_id_ && m.epoch == status_epoch_;
    const bool none_known = seq_run_id_ == 0 && status_run_id_ == 0;
    if (!units_run && !status_run && !none_known) return;
  }
  const size_t g = static_cast<size_t>(m.genotype_dim);
  for (int i = 0; i < m.count; ++i)
    parents_.add(m.run_id, m.epoch, m.elite[i], m.values.data() + static_cast<size_t>(i) * g, g);
  for (int r = 0; r < m.n_recipes; ++r) {
    ParentRecipe recipe;
    recipe.parent1 = m.recipe_parent1[r];
    recipe.parent2 = m.recipe_parent2[r];
    recipe.iso_sigma = m.recipe_iso_sigma[r];
    recipe.line_sigma = m.recipe_line_sigma[r];
    recipe.key = static_cast<uint64_t>(m.recipe_key[r]);
    recipe.iso_element = static_cast<uint64_t>(m.recipe_iso_element[r]);
    recipe.line_element = static_cast<uint64_t>(m.recipe_line_element[r]);
    recipe.digest = static_cast<uint64_t>(m.recipe_digest[r]);
    if (!parents_.add_recipe(m.run_id, m.epoch, m.recipe_elite[r], recipe)) {
      ++parents_rejected_;
      log_warning("parents", "rejected a parent recipe whose parents are not older elites");
    }
  }
  parents_.retire(m.run_id, m.epoch, m.retired);
  parents_.mark_unknown(m.run_id, m.epoch, m.unknown);
  const uint64_t evicted = parents_.evicted();
  if (evicted > parents_evicted_) {
    parents_evicted_ = evicted;
    log_warning("parent-cache", "the parent cache is full (" + std::to_string(options_.parent_cache_bytes >> 20) +
                                    " MB; " + std::to_string(evicted) +
                                    " parents dropped, to be asked for again): give it more with --parent-cache-mb");
  }
}

std::vector<ParentCache::Genotype> Worker::unit_parents(const qdwire::eval_batch_t& unit, const float* lower,
                                                        const float* upper) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto give_up = start + std::chrono::microseconds(static_cast<int64_t>(options_.parent_wait_s * 1e6));
  // The master announces parents before the units that name them, but they travel on
  // different sockets and a busy worker may not have read the announcement yet: a unit that
  // names elites newer than any heard waits kAheadWait before asking; one whose parents
  // should be here (lost, evicted) asks at once, a round trip being far shorter than any
  // wait. While answers keep arriving it does not ask again; kQuietWait after the last one
  // it asks for what is still missing. Asking again is cheap (what is missing comes back on
  // the worker's own address), so the waits are short: a lossy network costs round trips.
  constexpr double kFirstBackoffS = 0.005, kLastBackoffS = 0.04;
  constexpr auto kQuietWait = std::chrono::milliseconds(5);
  double backoff_s = kFirstBackoffS;
  auto next_ask = start;
  bool ahead_checked = false;
  // The master's "unknown" answers before this unit asked may be about an older unit.
  const uint64_t unknown_before = parents_.unknown_marks();
  size_t missing_before = SIZE_MAX;
  std::vector<int64_t> missing;
  for (;;) {
    std::vector<ParentCache::Genotype> found =
        parents_.find(unit.run_id, unit.epoch, unit.parent_elite, unit.parent_digest,
                      static_cast<size_t>(unit.genotype_dim), lower, upper, missing);
    if (missing.empty()) return found;
    const auto now = Clock::now();
    if (missing.size() < missing_before && missing_before != SIZE_MAX) {
      next_ask = now + kQuietWait;
      backoff_s = kFirstBackoffS;
    }
    missing_before = missing.size();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) throw std::runtime_error("the worker is stopping");
    }
    if (parents_.any_unknown(unit.run_id, unit.epoch, missing, unknown_before)) throw LateUnit();
    if (!ahead_checked) {
      ahead_checked = true;
      if (*std::max_element(missing.begin(), missing.end()) > parents_.newest_heard(unit.run_id, unit.epoch))
        next_ask = start + kAheadWait;
    }
    if (now >= give_up) {
      ++parents_missing_units_;
      throw std::runtime_error(std::to_string(missing.size()) + " of the unit's " +
                               std::to_string(unit.n_parent_refs) + " parents never arrived (first: elite " +
                               std::to_string(missing.front()) + ")");
    }
    if (now >= next_ask) {
      const size_t bytes_each = 4 * std::max<size_t>(1, static_cast<size_t>(unit.genotype_dim));
      const size_t most = std::clamp<size_t>(kMaxMissingBytesAsked / bytes_each, 1, kMaxMissingAsked);
      if (missing.size() > most) missing.resize(most);
      ++parent_requests_;
      parents_asked_ += static_cast<int64_t>(missing.size());
      send_request(missing);
      next_ask = now + std::chrono::microseconds(static_cast<int64_t>(backoff_s * 1e6));
      backoff_s = std::min(kLastBackoffS, 2 * backoff_s);
    }
    parents_.wait(std::min(next_ask, give_up));
  }
}

void Worker::send_request(const std::vector<int64_t>& missing) {
  qdwire::work_request_t req;
  req.utime = utime_now();
  req.worker_id = options_.id;
  const Credit c = credit();
  req.run_id = c.run_id;
  req.epoch = c.epoch;
  req.free_slots = c.free_slots;
  req.last_seq_received = c.last_seq;
  req.own_address = own_address_;
  req.missing_parents = missing;
  req.n_missing = static_cast<int32_t>(missing.size());
  answer_bus(c.reply_address).publish_message(channels_.request(), req);
}

void Worker::update_warnings() {
  const auto now = std::chrono::steady_clock::now();
  const double silent = std::chrono::duration<double>(now - last_status_).count();
  if (silent > options_.no_master_warning_s) {
    std::string others;
    for (const auto& [prefix, seen] : other_prefixes_)
      if (std::chrono::duration<double>(now - seen).count() < silent)
        others += (others.empty() ? "" : ", ") + prefix;
    warnings_.set("no-master", "no master heard on prefix " + channels_.prefix + " for " +
                                   std::to_string(static_cast<int>(silent)) + " s" +
                                   (others.empty() ? "" : " (masters heard on prefix " + others +
                                                              ": see --prefix)"));
  } else {
    warnings_.clear("no-master");
  }
  const uint64_t rejected = bus_.auth_rejected() + (own_bus_ ? own_bus_->auth_rejected() : 0);
  if (rejected > auth_rejected_)
    warnings_.set("hmac", "dropped " + std::to_string(rejected) +
                              " messages without a valid HMAC tag (the last on " +
                              bus_.last_auth_rejected_channel() +
                              "): does the master use this worker's --key-file?");
  else
    warnings_.clear("hmac");
  auth_rejected_ = rejected;
  if (std::chrono::duration<double>(now - last_run_seen_).count() > 3.0) warnings_.clear("two-masters");
  if (silent < 1.0) warnings_.clear("signed");
}

void Worker::check_hung_units() {
  if (options_.unit_timeout_s <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  qdwire::eval_batch_t unit{};
  double seconds = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [thread, r] : running_) {
      const double s = std::chrono::duration<double>(now - r.since).count();
      if (s > options_.unit_timeout_s && s > seconds) unit = r.unit, seconds = s;
    }
  }
  if (seconds == 0) return;
  std::ostringstream hung;
  hung << "worker " << options_.id << ": unit " << unit.unit_id << " has been evaluating for "
       << static_cast<int64_t>(seconds) << " s, more than --unit-timeout " << options_.unit_timeout_s
       << " s (a task that hangs?)";
  // Its failure, so that the master spends the unit's attempt: a unit that hangs every
  // worker ends in quarantine.
  WorkResult failure(unit, options_.id);
  failure.fail(false, hung.str());
  answer_bus(unit.reply_address).publish_message(channels_.result(), failure.message());
  if (on_hung) return on_hung(hung.str());
  // The thread cannot be stopped or joined: end the process, for its supervisor to restart.
  std::cerr << hung.str() << ": exiting with code 3; the master sends the unit to another worker\n" << std::flush;
  std::_Exit(3);
}

void Worker::send_heartbeat() {
  check_hung_units();
  update_warnings();
  qdwire::worker_heartbeat_t hb;
  hb.utime = utime_now();
  hb.worker_id = options_.id;
  hb.host = host_;
  hb.pid = static_cast<int32_t>(getpid());
  hb.threads = evaluating_threads();
  const Credit c = credit();
  hb.run_id = c.run_id;
  hb.epoch = c.epoch;
  hb.free_slots = c.free_slots;
  hb.last_seq_received = c.last_seq;
  hb.own_address = own_address_;
  hb.replies_sent = replies_sent_;
  hb.units_received = units_received_;
  hb.units_done = units_done_;
  hb.evaluations_done = evaluations_done_;
  hb.units_rejected = units_rejected_;
  hb.busy_seconds = static_cast<double>(busy_us_) * 1e-6;
  hb.warnings = warnings_.texts();
  hb.n_warnings = static_cast<int32_t>(hb.warnings.size());
  hb.tasks = served_tasks_;
  hb.n_tasks = static_cast<int32_t>(hb.tasks.size());
  bus_.publish_message(channels_.heartbeat(), hb);
}

void Worker::schedule_heartbeat() {
  heartbeat_timer_.expires_after(
      std::chrono::microseconds(static_cast<int64_t>(options_.heartbeat_period_s * 1e6)));
  const auto due = heartbeat_timer_.expiry();
  heartbeat_timer_.async_wait([this, due](const boost::system::error_code& ec) {
    if (ec) return;
    // A late timer means the io thread was busy (qd-run's master in a long emitter call on
    // it): what arrived meanwhile waits unread, so that time is not the master's silence.
    const auto late = std::chrono::steady_clock::now() - due;
    if (late > std::chrono::milliseconds(500)) last_status_ += late;
    send_heartbeat();
    schedule_heartbeat();
  });
}

}  // namespace qdfleet
