#include "worker/worker.h"

#include <unistd.h>

#include <boost/asio/post.hpp>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "common/spin_wait.h"
#include "common/wire/own_address.h"
#include "common/wire/agent_training.h"
#include "common/wire/variation_unit.h"
#include "common/wire/work_unit.h"
#include "common/tasks/evaluator.h"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/train_result_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {

namespace {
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
      replies_(bus, options.own_address,
               [this](const std::string& key, const std::string& text) { log_warning(key, text); }),
      options_(std::move(options)),
      channels_(options_.channel_prefix),
      host_(hostname()),
      heartbeat_timer_(io),
      idle_timer_(io),
      training_(options_.agent_cache_bytes),
      parents_(options_.parent_cache_bytes, options_.parent_wait_s,
               {[this](const std::string& key, const std::string& text) { log_warning(key, text); },
                [this](const std::vector<int64_t>& missing) { send_request(missing); },
                [this] {
                  std::lock_guard<std::mutex> lock(mutex_);
                  return stopping_;
                }}),
      evaluation_({options_.null_evaluator, options_.null_recipes, options_.cuda}, parents_),
      masters_(channels_.prefix, options_.no_master_warning_s, options_.quiet),
      watchdog_(options_.unit_timeout_s) {
  if (options_.threads < 0 || evaluating_threads() < 1) throw std::invalid_argument("worker needs at least one thread");
  if (options_.id.empty()) throw std::invalid_argument("worker id must not be empty");
  if (options_.slots_per_thread < 1) options_.slots_per_thread = 1;
  served_tasks_ = EvaluationHandler::served_tasks(options_.cuda);
}

Worker::~Worker() { stop(); }

void Worker::start() {
  subscribe_work(bus_);
  if (options_.own_address) own_address_ = qdfleet::own_address(bus_.url(), channels_.prefix + "/worker/" + options_.id);
  if (!own_address_.empty()) {
    try {
      own_bus_ = bus_.open_like(url_at(bus_.url(), own_address_), LcmBus::Mode::kReceive);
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
      masters_.heard_other_prefix(Channels::prefix_of(channel));
  });
  masters_.start();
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
      if (watchdog_.idle()) break;
    }
    check_hung_units();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (auto& t : pool_) t.join();
  pool_.clear();
  heartbeat_timer_.cancel();
  idle_timer_.cancel();
  if (own_bus_) own_bus_->stop();
  replies_.stop();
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
        parents_.count_bytes(n);
        parents_.reject();
      });
}

void Worker::on_work(qdwire::eval_batch_t& unit, size_t size) {
  work_bytes_received_ += static_cast<int64_t>(size);
  if (!well_formed(unit)) return refuse("unit", "a malformed work unit");
  replies_.open(unit.reply_address);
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

void Worker::on_malformed_status(const uint8_t* data, size_t size) {
  qdwire::master_status_t status;
  if (!bus_.has_auth() && signed_message(data, size, status)) masters_.heard_signed_status();
}

void Worker::on_status(const qdwire::master_status_t& status) {
  const MasterWatch::Heard heard = masters_.on_status(status);
  if (heard.new_run) {
    // Announce at once instead of at the next heartbeat.
    send_heartbeat();
    send_request();
  }
  if (heard.completed && options_.exit_on_done && on_done) on_done();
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
  watchdog_.started(unit);
  const bool unreported = unit.worker_seq > reported_seq_;
  lock.unlock();
  // The master must know a unit arrived before it runs: should the task kill this process,
  // the unit's attempt is then spent (a poison unit is quarantined), not taken for lost.
  // on_work acknowledges every unit, but a free thread may take it before that.
  if (unreported) send_request();
  evaluate_unit(unit, slot);
  lock.lock();
  --running_units_;
  watchdog_.finished();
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

void Worker::log_warning(const std::string& key, const std::string& text) {
  if (options_.quiet) return;
  std::lock_guard<std::mutex> lock(log_mutex_);
  log_.warn(key, "worker " + options_.id + ": " + text);
}

void Worker::on_learner(const qdwire::learner_chunk_t& chunk) {
  const std::string refused = variation_.add_learner(chunk);
  if (!refused.empty()) refuse("learner", "a learner chunk (" + refused + ")");
}

void Worker::on_variation(qdwire::variation_unit_t& unit) {
  if (!well_formed(unit)) return refuse("unit", "a malformed variation unit");
  replies_.open(unit.reply_address);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    variation_queue_.push_back(std::move(unit));
    work_posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_one();
}

void Worker::vary_unit(const qdwire::variation_unit_t& unit) {
  const auto t0 = std::chrono::steady_clock::now();
  qdwire::variation_result_t r = variation_.vary(unit, options_.id);
  if (r.status == qdwire::variation_result_t::STATUS_BAD_UNIT)
    log_warning("variation", "cannot vary unit " + std::to_string(unit.unit_id) + ": " + r.error);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.seconds = seconds;
  r.utime = utime_now();
  busy_us_ += static_cast<int64_t>(seconds * 1e6);
  replies_.bus_for(unit.reply_address).publish_message(channels_.variation_result(), r);
}

void Worker::on_agent_piece(const qdwire::agent_blob_t& piece) {
  if (!well_formed(piece)) return refuse("agent", "an agent piece (malformed)");
  const std::string refused = training_.add_piece(piece);
  if (!refused.empty()) refuse("agent", "an agent piece (" + refused + ")");
}

void Worker::on_train(qdwire::train_unit_t& unit) {
  if (!well_formed(unit)) return refuse("unit", "a malformed train unit");
  replies_.open(unit.reply_address);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    train_queue_.push_back(std::move(unit));
    work_posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_one();
}

void Worker::train_unit(const qdwire::train_unit_t& unit) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<qdwire::train_result_t> answers = training_.train(unit, options_.id);
  if (answers.size() == 1 && answers[0].status == qdwire::train_result_t::STATUS_BAD_UNIT)
    log_warning("train", "cannot train agent " + std::to_string(unit.agent) + ": " + answers[0].error);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  busy_us_ += static_cast<int64_t>(seconds * 1e6);
  LcmBus& bus = replies_.bus_for(unit.reply_address);
  for (qdwire::train_result_t& a : answers) {
    a.utime = utime_now();
    a.seconds = seconds;
    bus.publish_message(channels_.train_result(), std::move(a));
  }
}

void Worker::evaluate_unit(const qdwire::eval_batch_t& unit, EvaluatorSlot& slot) {
  const auto t0 = std::chrono::steady_clock::now();
  EvaluationAnswer answer = evaluation_.evaluate(unit, options_.id, slot);
  if (answer.late) return;  // the master would drop the answer
  qdwire::eval_result_t& result = answer.result.message();
  if (result.status != qdwire::eval_result_t::STATUS_OK)
    log_warning("eval", "cannot evaluate unit " + std::to_string(unit.unit_id) + ": " + result.error);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.eval_seconds = seconds;
  busy_us_ += static_cast<int64_t>(seconds * 1e6);
  ++units_done_;
  // The chunks first: the master completes the unit when the result finds them there.
  LcmBus& reply = replies_.bus_for(unit.reply_address);
  for (qdwire::trajectory_chunk_t& c : answer.chunks) reply.publish_message(channels_.trajectory(), std::move(c));
  reply.publish_message(channels_.result(), std::move(result));
}

void Worker::refuse(const std::string& key, const std::string& what) {
  ++units_rejected_;
  log_warning(key, "rejected " + what);
}

void Worker::on_parents(const qdwire::parent_genotypes_t& m, size_t size) {
  parents_.count_bytes(size);
  if (options_.null_recipes) return;  // it needs no parent
  if (!ParentHandler::well_formed(m)) return parents_.reject();
  {
    // The run whose units it holds, or the one the master's STATUS names (or, before it has
    // heard of any, the first it hears of): a worker that gets its first unit generations
    // into the run must hold what was announced before it. An announcement of another run
    // (late, or forged) must not displace its parents.
    std::lock_guard<std::mutex> lock(mutex_);
    const bool units_run = m.run_id == seq_run_id_ && m.epoch == seq_epoch_;
    const bool status_run = m.run_id == masters_.status_run_id() && m.epoch == masters_.status_epoch();
    const bool none_known = seq_run_id_ == 0 && masters_.status_run_id() == 0;
    if (!units_run && !status_run && !none_known) return;
  }
  parents_.add(m);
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
  replies_.bus_for(c.reply_address).publish_message(channels_.request(), req);
}

void Worker::check_hung_units() {
  const std::optional<UnitWatchdog::Hung> found = watchdog_.hung();
  if (!found) return;
  const qdwire::eval_batch_t& unit = found->unit;
  std::ostringstream hung;
  hung << "worker " << options_.id << ": unit " << unit.unit_id << " has been evaluating for "
       << static_cast<int64_t>(found->seconds) << " s, more than --unit-timeout " << options_.unit_timeout_s
       << " s (a task that hangs?)";
  // Its failure, so that the master spends the unit's attempt: a unit that hangs every
  // worker ends in quarantine.
  WorkResult failure(unit, options_.id);
  failure.fail(false, hung.str());
  replies_.bus_for(unit.reply_address).publish_message(channels_.result(), failure.message());
  if (on_hung) return on_hung(hung.str());
  // The thread cannot be stopped or joined: end the process, for its supervisor to restart.
  std::cerr << hung.str() << ": exiting with code 3; the master sends the unit to another worker\n" << std::flush;
  std::_Exit(3);
}

void Worker::send_heartbeat() {
  check_hung_units();
  masters_.update(bus_.auth_rejected() + (own_bus_ ? own_bus_->auth_rejected() : 0),
                  bus_.last_auth_rejected_channel());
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
  hb.replies_sent = replies_.replies_sent();
  hb.units_received = units_received_;
  hb.units_done = units_done_;
  hb.evaluations_done = evaluation_.evaluations_done();
  hb.units_rejected = units_rejected_;
  hb.busy_seconds = static_cast<double>(busy_us_) * 1e-6;
  hb.warnings = masters_.warnings();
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
    if (late > std::chrono::milliseconds(500)) masters_.not_listening_for(late);
    send_heartbeat();
    schedule_heartbeat();
  });
}

}  // namespace qdfleet
