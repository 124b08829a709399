// Longer than 500 lines: the run's event loop. Its handlers (requests, heartbeats, results,
// timers) and a generation's steps (ask, issue, dispatch, tell, end) change one state
// together, the batches in flight, the scheduler and the timers, and are checked most
// easily side by side; what each protocol keeps of its own lives beside it (fleet_variation.h,
// fleet_training.h, parent_announcer.h, worker_roster.h, run_outputs.h, batches_in_flight.h).
#include "master/run/master.h"

#include <boost/asio/post.hpp>

#include <algorithm>
#include <cmath>

#include <unistd.h>

#include <csignal>
#include <iostream>

#include "common/config_error.h"
#include "common/rng.h"
#include "common/tasks/task_table.h"
#include "common/wire/own_address.h"
#include "master/emitters/policy_gradient.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "master/run/generation.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {

namespace {

constexpr double kTickSeconds = 0.05;

int64_t new_run_id() {
  const auto t = std::chrono::high_resolution_clock::now().time_since_epoch().count();
  const uint64_t id = mix64(static_cast<uint64_t>(t) ^ (static_cast<uint64_t>(getpid()) << 32));
  return static_cast<int64_t>(id & 0x7FFFFFFFFFFFFFFFULL) | 1;  // positive and never 0
}

SchedulerOptions scheduler_options(const config::SchedulerConfig& c) {
  SchedulerOptions o;
  o.lease_floor_s = c.lease_floor_s();
  o.lease_factor = c.lease_factor();
  o.worker_timeout_s = c.worker_timeout_s();
  o.max_attempts = static_cast<int>(c.max_attempts());
  o.backup_floor_s = c.backup_floor_s();
  o.backup_factor = c.backup_factor();
  return o;
}

std::string task_bytes(const Experiment& e) {
  std::string bytes;
  e.config.task().SerializeToString(&bytes);
  return bytes;
}

// The master's own threads for policy-gradient children: the emitter's setting.
int policy_gradient_threads(const config::EmitterConfig& e) {
  return learner_threads(e.has_qd_pg() ? e.qd_pg().threads() : e.pga_me().threads());
}

int agent_training_threads(const config::EmitterConfig& e) {
  return learner_threads(e.has_pbt() ? e.pbt().agents().threads() : e.pbt_me().agents().threads());
}

}  // namespace

Master::Master(boost::asio::io_context& io, LcmBus& bus, Experiment& experiment,
               MasterOptions options)
    : io_(io),
      bus_(bus),
      experiment_(experiment),
      options_(options),
      channels_(experiment.config.channel_prefix()),
      run_id_(experiment.run_id != 0 ? experiment.run_id : new_run_id()),
      scheduler_(scheduler_options(experiment.config.scheduler()), run_id_),
      routes_(bus, run_id_, options.own_addresses),
      reporter_(experiment, scheduler_, std::move(options)),
      roster_(experiment.config, reporter_.warnings(), options_.no_worker_warning_s),
      outputs_(reporter_, options_.out_dir, options_.output_retry_s),
      writer_(run_id_, static_cast<int32_t>(experiment.epoch), task_bytes(experiment),
              experiment.spec.genotype_dim),
      parent_refs_(parent_references_on(experiment.config.scheduler(), experiment.spec.genotype_dim,
                                        !bus.in_process())),
      unit_cost_{work_unit::overhead_bytes(task_bytes(experiment).size()),
                 work_unit::kBytesPerCandidate, work_unit::base_bytes(experiment.spec.genotype_dim),
                 work_unit::kMaxBases, work_unit::kBytesPerIsoline,
                 parent_refs_ ? work_unit::kBytesPerParentRef : 0},
      tick_timer_(io),
      backup_timer_(io),
      clock_zero_(std::chrono::steady_clock::now()) {
  experiment_.run_id = run_id_;
  async_ = experiment_.config.scheduler().mode() == config::SchedulerConfig::ASYNCHRONOUS;
  if (capability<LearnsFromTrajectories>(*experiment_.emitter)) {
    const TaskSpec::Mdp& mdp = experiment_.spec.mdp;
    const int rows = trajectory_chunk_rows(mdp.shape(), static_cast<int>(experiment_.config.scheduler().max_unit_bytes()));
    trajectories_ = std::make_unique<TrajectoryAssembly>(mdp.shape(), mdp.episode_length, rows);
  }
  writer_.set_parent_refs(parent_refs_);
  if (parent_refs_)
    parents_ = std::make_unique<ParentAnnouncer>(bus, channels_, run_id_, static_cast<int32_t>(experiment_.epoch),
                                                 experiment_.spec.genotype_dim,
                                                 static_cast<int>(experiment_.config.scheduler().max_unit_bytes()));
  if (experiment_.config.scheduler().policy_gradients_on_workers()) {
    deferred_children_ = capability<DefersPolicyGradients>(*experiment_.emitter);
    if (deferred_children_) deferred_children_->defer_policy_gradients(true);
    variation_ = std::make_unique<FleetVariation>(
        io, bus, routes_, channels_, run_id_,
        static_cast<int32_t>(experiment_.epoch), task_bytes(experiment_),
        static_cast<int>(experiment_.config.scheduler().max_unit_bytes()), policy_gradient_threads(experiment_.config.emitter()),
        experiment_.config.scheduler().lease_floor_s(), reporter_);
  }
  if (experiment_.config.scheduler().agents_on_workers()) {
    deferred_training_ = capability<DefersTraining>(*experiment_.emitter);
    if (deferred_training_ == nullptr)
      throw ConfigError("config: scheduler.agents_on_workers: the emitter trains no agents");
    deferred_training_->defer_training(true);
    training_ = std::make_unique<FleetTraining>(
        io, routes_, channels_, run_id_, static_cast<int32_t>(experiment_.epoch),
        static_cast<int>(experiment_.config.scheduler().max_unit_bytes()), agent_training_threads(experiment_.config.emitter()),
        reporter_);
  }
}

Master::NotListening::~NotListening() {
  const double seconds = master_.now() - start_;
  master_.scheduler_.not_listening_for(seconds);
  master_.roster_.not_listening_for(seconds);
}

double Master::now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_zero_).count();
}

double Master::loop_seconds() const {
  const double end = finished_ ? finish_time_ : now();
  return loop_base_ + (end - loop_start_);
}

void Master::start() {
  experiment_.emitter->set_keepalive([this] { publish_status(); });
  subscribe_requests(bus_, false);
  bus_.subscribe_message<qdwire::worker_heartbeat_t>(
      channels_.heartbeat(), [this](qdwire::worker_heartbeat_t& hb, size_t) { on_heartbeat(hb); },
      [this](const uint8_t* d, size_t n) { on_malformed_heartbeat(d, n); });
  // Another master's STATUS (an undecodable one is not this master's business).
  bus_.subscribe_message<qdwire::master_status_t>(channels_.status(),
                                                  [this](qdwire::master_status_t& s, size_t) { on_status(s); });
  subscribe_answers(bus_, false);
  open_reply_bus();
  loop_base_ = experiment_.loop_seconds;
  loop_start_ = now();
  reporter_.start(loop_start_);
  if (experiment_.epoch > 0) outputs_.resumed_at(experiment_.generation);
  next_progress_ = loop_start_ + experiment_.config.output().progress_period_s();
  roster_.start(loop_start_);
  publish_status();  // lets idle workers know at once that a run has started
  next_status_ = loop_start_ + experiment_.config.output().status_period_s();
  tick();
  if (experiment_.finished()) {
    finish(0);
    return;
  }
  next_batch_ = experiment_.generation;
  refill();
}

void Master::subscribe_requests(LcmBus& bus, bool via_reply) {
  bus.subscribe_message<qdwire::work_request_t>(
      channels_.request(),
      [this, via_reply](qdwire::work_request_t& req, size_t) {
        TallyScope busy(busy_);
        on_request(req, via_reply);
      },
      [this](const uint8_t*, size_t) { reporter_.reject("malformed request"); });
}

void Master::subscribe_answers(LcmBus& bus, bool via_reply) {
  bus.subscribe_message<qdwire::eval_result_t>(
      channels_.result(),
      [this, via_reply](qdwire::eval_result_t& r, size_t n) {
        TallyScope busy(busy_);
        on_result(r, n, via_reply);
      },
      [this](const uint8_t*, size_t) { reporter_.reject("malformed result"); });
  if (trajectories_)
    bus.subscribe_message<qdwire::trajectory_chunk_t>(
        channels_.trajectory(),
        [this, via_reply](qdwire::trajectory_chunk_t& c, size_t n) { on_trajectory(c, n, via_reply); },
        [this](const uint8_t*, size_t) { reporter_.reject("malformed trajectory chunk"); });
  if (variation_)
    bus.subscribe_message<qdwire::variation_result_t>(
        channels_.variation_result(),
        [this, via_reply](qdwire::variation_result_t& r, size_t n) { variation_->on_result(r, n, via_reply); },
        [this](const uint8_t*, size_t) { reporter_.reject("malformed variation result"); });
  if (training_)
    bus.subscribe_message<qdwire::train_result_t>(
        channels_.train_result(),
        [this, via_reply](qdwire::train_result_t& r, size_t n) {
          TallyScope busy(busy_);
          training_->on_result(r, n, via_reply);
        },
        [this](const uint8_t*, size_t) { reporter_.reject("malformed train result"); });
}

void Master::open_reply_bus() {
  if (!options_.own_addresses) return;
  const std::string address = own_address(bus_.url(), channels_.prefix + "/master");
  if (address.empty()) return;  // not udpm
  try {
    reply_bus_ = bus_.open_like(url_at(bus_.url(), address), LcmBus::Mode::kReceive);
  } catch (const std::runtime_error& e) {
    // LCM's self test fails where a firewall drops the address: the shared group still works.
    reporter_.warn("reply-address", "cannot hear answers on the master's own address " + address + " (" +
                                        e.what() + "; a firewall?): the workers answer on the shared group");
    return;
  }
  subscribe_answers(*reply_bus_, true);
  subscribe_requests(*reply_bus_, true);
  routes_.set_reply_address(address);
}

void Master::on_request(const qdwire::work_request_t& req, bool via_reply) {
  if (req.worker_id.empty()) return reporter_.reject("malformed request");
  if (via_reply) routes_.heard_reply(req.worker_id);
  if (!req.own_address.empty() && !valid_own_address(req.own_address))
    return reporter_.reject("request with an invalid own address");
  const int64_t seq_run = sequence_run(req.run_id, req.epoch);
  heard_route(req.worker_id, req.own_address, seq_run, req.last_seq_received);
  // Units go to a worker once a heartbeat has said it serves the run's task.
  if (!roster_.known(req.worker_id)) scheduler_.set_serves_task(req.worker_id, false);
  scheduler_.on_credit(req.worker_id, seq_run, req.free_slots, req.last_seq_received, -1, now());
  if (req.n_missing > 0 && parents_) {
    // To the asking worker's own address: the others have these.
    parents_->requested(req.missing_parents, now(), routes_.bus_for(req.worker_id));
    reporter_.sent_work(parents_->take_new_bytes());
  }
  dispatch();
}

void Master::on_malformed_heartbeat(const uint8_t* data, size_t size) {
  qdwire::worker_heartbeat_t hb;
  if (!bus_.has_auth() && signed_message(data, size, hb))
    reporter_.warnings().set("signed", "workers sign their messages (--key-file) but this master "
                                       "has no key: give it the workers' --key-file");
  reporter_.reject("malformed heartbeat");
}

void Master::on_heartbeat(const qdwire::worker_heartbeat_t& hb) {
  if (hb.worker_id.empty()) return reporter_.reject("malformed heartbeat");
  if (!hb.own_address.empty() && !valid_own_address(hb.own_address))
    return reporter_.reject("heartbeat with an invalid own address");
  const int64_t seq_run = sequence_run(hb.run_id, hb.epoch);
  heard_route(hb.worker_id, hb.own_address, seq_run, hb.last_seq_received);
  const double t = now();
  if (routes_.heard_replies(hb.worker_id, hb.replies_sent, t))
    reporter_.warn("reply:" + hb.worker_id, "the answers of worker " + hb.worker_id +
                                                " to the master's own address do not arrive: it answers on the "
                                                "shared group from now on (a firewall that admits only the shared "
                                                "group? see deploy/multihost/README.md)");
  const WorkerRoster::Restart restart = roster_.heard(hb, t);
  if (restart.restarted) {
    // The old process's units are lost now, not after worker_timeout_s, and those it had
    // received spend an attempt, so that a unit that kills its workers ends in quarantine.
    const int requeued = scheduler_.on_restart(hb.worker_id);
    drop_quarantined();
    reporter_.warn("restart:" + hb.worker_id, "worker " + hb.worker_id + " restarted (" + restart.previous +
                                                 " -> " + restart.current + "): " + std::to_string(requeued) +
                                                 " of its units sent again");
  }
  scheduler_.set_serves_task(hb.worker_id, roster_.serves_task(hb.worker_id, hb.tasks));
  for (const std::string& w : hb.warnings) reporter_.warn("worker:" + hb.worker_id + w, "worker " + hb.worker_id + ": " + w);
  scheduler_.on_credit(hb.worker_id, seq_run, hb.free_slots, hb.last_seq_received, hb.threads, t);
  dispatch();
}

int64_t Master::sequence_run(int64_t run_id, int32_t epoch) const {
  return epoch == static_cast<int32_t>(experiment_.epoch) ? run_id : 0;
}

void Master::heard_route(const std::string& worker, const std::string& address, int64_t run_id, int64_t last_seq) {
  if (parents_) parents_heard_from_.emplace(worker, parents_->messages());
  if (routes_.heard(worker, address, run_id, last_seq, now()))
    reporter_.warn("route:" + worker, "worker " + worker + " has not received the units sent to its own address " +
                                          address + ": sending them on the shared group (a firewall that admits "
                                          "only the shared group? see deploy/multihost/README.md)");
}

void Master::on_status(const qdwire::master_status_t& s) {
  if (s.run_id == run_id_ || s.done) return;
  roster_.heard_other_master(s, now());
}

void Master::on_result(const qdwire::eval_result_t& r, size_t size, bool via_reply) {
  if (via_reply) {
    routes_.heard_reply(r.worker_id);
    reporter_.heard_on_reply_address();
  }
  if (r.run_id != run_id_ || r.epoch != static_cast<int32_t>(experiment_.epoch))
    return reporter_.reject("result from another run or epoch");
  const double t = now();
  const BatchesInFlight::UnitRef* unit = batches_.unit(r.unit_id);
  if (unit == nullptr) {
    // Not of a batch in flight: a late duplicate of an earlier one, or never issued.
    if (scheduler_.on_result(r.unit_id, r.worker_id, -1, t) == Scheduler::Outcome::kUnknown)
      reporter_.reject("result for an unknown unit");
    return;
  }
  if (r.status != qdwire::eval_result_t::STATUS_OK) {
    reporter_.warn("failed:" + r.worker_id,
                   "worker " + r.worker_id + " could not evaluate a unit: " + r.error);
    scheduler_.on_failure(r.unit_id, r.worker_id);
    drop_quarantined();
    dispatch();
    return;
  }
  const int d = experiment_.spec.descriptor_dim;
  const bool recorded = records_trajectories(unit->batch);
  if (!result_fits(r, unit->span.count, d) || (!recorded && r.trajectory_chunks != 0))
    return reporter_.reject("result with wrong sizes");
  // A task with episodes: every result says how many steps each ran (the budget counts them).
  const int episode_length = experiment_.spec.episode_length;
  if (episode_length > 0 ? !steps_fit(r, episode_length) : r.n_steps != 0)
    return reporter_.reject("result with wrong step counts");
  // Workers send invalid candidates as invalid: a valid NaN or infinity is not theirs, and
  // the genuine result must still win the unit.
  if (!valid_values_finite(r)) return reporter_.reject("result with non-finite values");
  if (!recorded) return accept_result(r, size, {});
  if (!scheduler_.is_open(r.unit_id)) {
    scheduler_.on_result(r.unit_id, r.worker_id, -1, t);  // a duplicate: counted there
    return;
  }
  const std::string refused = trajectories_->add_result(r, size);
  if (!refused.empty()) return reporter_.reject(refused);
  accept_if_whole(r.unit_id);  // unless chunks are still on their way
}

void Master::on_trajectory(const qdwire::trajectory_chunk_t& c, size_t size, bool via_reply) {
  if (via_reply) routes_.heard_reply(c.worker_id);
  if (c.run_id != run_id_ || c.epoch != static_cast<int32_t>(experiment_.epoch))
    return reporter_.reject("trajectory from another run or epoch");
  if (batches_.unit(c.unit_id) == nullptr || !scheduler_.is_open(c.unit_id)) {
    // Of a unit answered already (a late copy) or never issued.
    if (!batches_.issued(c.unit_id)) reporter_.reject("trajectory for an unknown unit");
    return;
  }
  const std::string refused = trajectories_->add_chunk(c, size);
  if (!refused.empty()) return reporter_.reject(refused);
  accept_if_whole(c.unit_id);
}

void Master::accept_if_whole(int64_t unit_id) {
  if (!trajectories_->complete(unit_id)) return;
  TrajectoryAssembly::Whole whole = trajectories_->take(unit_id);
  accept_result(whole.result, whole.encoded_bytes, std::move(whole.trajectories));
}

bool Master::records_trajectories(uint64_t index) const {
  return trajectories_ != nullptr && batches_.at(index).candidates.trajectories_wanted();
}

void Master::accept_result(const qdwire::eval_result_t& r, size_t bytes,
                           std::vector<Trajectory> trajectories) {
  const BatchesInFlight::UnitRef unit = *batches_.unit(r.unit_id);
  const UnitSpan span = unit.span;
  const uint64_t index = unit.batch;
  if (scheduler_.on_result(r.unit_id, r.worker_id, r.eval_seconds, now()) !=
      Scheduler::Outcome::kAccepted)
    return;  // a duplicate of a unit already answered (counted by the scheduler)
  reporter_.accepted_result(bytes);
  batches_.store(r, std::move(trajectories));
  const BatchesInFlight::Batch& batch = batches_.at(index);
  if (async_) {
    // Steady state: this unit's candidates go into the archive now.
    const CandidateBatch unit_candidates = batch.candidates.slice(span.first, span.count);
    const Evaluations unit_results = batch.results.slice(span.first, span.count);
    const NotListening not_listening(*this);
    tell_and_count(experiment_, index, unit_candidates, unit_results);
  }
  candidates_back(index, span.count);
  dispatch();
}

void Master::candidates_back(uint64_t index, int count) {
  const bool complete = batches_.candidates_back(index, count);
  if (async_) experiment_.evaluations += static_cast<uint64_t>(count);
  if (complete) complete_batch(index);
}

int Master::unit_count_limit(int candidates) const {
  const int size = static_cast<int>(experiment_.config.scheduler().unit_size());
  if (size > 0) return size;
  // One unit per worker thread: the fewest messages that still keep every thread busy.
  const int threads = std::max(1, scheduler_.total_threads());
  return std::max(1, (candidates + threads - 1) / threads);
}

void Master::refill() {
  const size_t in_flight =
      async_ ? std::max<uint32_t>(1, experiment_.config.scheduler().async_batches_in_flight()) : 1;
  const uint64_t max_generations = experiment_.config.budget().max_generations();
  while (!finished_ && batches_.size() < in_flight) {
    const uint64_t remaining = experiment_.remaining_evaluations();
    if (remaining <= batches_.outstanding()) break;
    // Every batch asked for becomes a generation: none past the limit.
    if (max_generations > 0 && next_batch_ >= max_generations) break;
    new_batch(remaining - batches_.outstanding());
  }
  dispatch();
}

void Master::new_batch(uint64_t budget) {
  // In synchronous mode the batch index is the generation number.
  const uint64_t index = next_batch_++;
  BatchesInFlight::Batch& batch = batches_.add(index);
  {
    const NotListening not_listening(*this);
    batch.candidates = experiment_.emitter->ask(index, *experiment_.archive);
  }
  if (std::shared_ptr<PolicyGradientWork> work =
          deferred_children_ ? deferred_children_->take_policy_gradient_work() : nullptr) {
    // The io thread goes on serving the fleet meanwhile: nothing to excuse.
    variation_->start(work, index, scheduler_.live_workers(), [this, index, budget, work] {
      work->write_children(batches_.at(index).candidates);
      issue_batch(index, budget);
      dispatch();
    });
    return;
  }
  issue_batch(index, budget);
}

void Master::issue_batch(uint64_t index, uint64_t budget) {
  BatchesInFlight::Batch& batch = batches_.at(index);
  cut_to_budget(batch.candidates, budget);
  const int n = batch.candidates.size();
  const std::vector<UnitSpan> spans =
      batches_.issue(index, experiment_.config.seed(), experiment_.spec.descriptor_dim, records_trajectories(index),
                     experiment_.spec.episode_length > 0, unit_count_limit(n),
                     static_cast<int>(experiment_.config.scheduler().max_unit_bytes()), unit_cost_);
  if (parents_) {
    parents_->add_batch(index, batch.candidates, *experiment_.archive, now());
    reporter_.sent_work(parents_->take_new_bytes());
  }
  scheduler_.enqueue(spans);
  if (n == 0) complete_batch(index);
}

void Master::arm_backup_timer() {
  const double due = scheduler_.next_backup_due();
  if (due == backup_due_) return;
  backup_due_ = due;
  if (!std::isfinite(due)) {
    backup_timer_.cancel();
    return;
  }
  // A millisecond late, so that the copies are due when it fires.
  backup_timer_.expires_after(std::chrono::microseconds(static_cast<int64_t>(std::max(0.0, due - now()) * 1e6) + 1000));
  backup_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || finished_) return;
    backup_due_ = HUGE_VAL;
    dispatch();
  });
}

void Master::dispatch() {
  TallyScope busy(busy_), dispatching(dispatching_);
  if (batches_.empty() || finished_) return;
  const std::vector<Assignment> assignments = scheduler_.assign(now());
  arm_backup_timer();
  if (assignments.empty()) return;
  if (!loop_started_) {
    // Waiting for the first worker is start-up, not optimisation time.
    loop_started_ = true;
    const double t = now();
    experiment_.setup_seconds += t - loop_start_;
    loop_start_ = t;
    reporter_.loop_started(t);
  }
  for (const Assignment& a : assignments) {
    const BatchesInFlight::UnitRef& ref = *batches_.unit(a.unit.unit_id);
    const BatchesInFlight::Batch& batch = batches_.at(ref.batch);
    const CandidateBatch& c = batch.candidates;
    writer_.set_trajectory_chunk_rows(records_trajectories(ref.batch) ? trajectories_->rows_per_chunk() : 0);
    writer_.set_reply_address(routes_.reply_address_for(a.worker_id));
    writer_.begin(a.unit.unit_id, static_cast<int64_t>(ref.batch), a.unit.first, a.worker_seq);
    // An elite goes by reference to a worker that was there when it was announced.
    const auto from = parents_heard_from_.find(a.worker_id);
    auto base = [&](int b) {
      const int64_t elite = c.base_elite(b);
      const bool held = parents_ && from != parents_heard_from_.end() && parents_->heard_since(elite, from->second);
      return WorkUnitWriter::Base{b, c.base(b), held ? elite : 0, c.base_digest(b)};
    };
    for (int i = a.unit.first; i < a.unit.first + a.unit.count; ++i) {
      if (c.is_isoline(i))
        writer_.add_isoline(base(c.base_of(i)), base(c.partner_of(i)), c.scale_of(i), c.line_scale_of(i),
                            c.noise_key_of(i), c.iso_element_of(i), c.line_element_of(i), batch.seeds[i]);
      else
        writer_.add(c.base_of(i), c.base(c.base_of(i)), c.scale_of(i), c.noise_key_of(i), batch.seeds[i],
                    c.exploration_of(i));
    }
    const qdwire::eval_batch_t& unit = writer_.unit();
    reporter_.sent_work(static_cast<size_t>(unit.getEncodedSize()));
    routes_.bus_for(a.worker_id).publish_message(channels_.work(a.worker_id), unit);
    routes_.sent(a.worker_id, a.worker_seq, now());
  }
}

bool Master::drop_quarantined() {
  const std::vector<UnitSpan> quarantined = scheduler_.take_quarantined();
  for (const UnitSpan& u : quarantined) {
    // Its candidates stay invalid (never inserted) and are counted, never silently lost.
    reporter_.warn("quarantine", "unit " + std::to_string(u.unit_id) + " (" +
                                     std::to_string(u.count) + " candidates) failed " +
                                     std::to_string(experiment_.config.scheduler().max_attempts()) +
                                     " times and is quarantined");
    experiment_.quarantined += static_cast<uint64_t>(u.count);
    if (const BatchesInFlight::UnitRef* ref = batches_.unit(u.unit_id)) candidates_back(ref->batch, u.count);
  }
  return !quarantined.empty();
}

void Master::complete_batch(uint64_t index) {
  if (parents_) parents_->forget(index);
  const BatchesInFlight::Batch batch = batches_.take(index, [this](int64_t unit_id) {
    if (trajectories_) trajectories_->forget(unit_id);
  });
  if (!async_) {
    const NotListening not_listening(*this);
    tell_and_count(experiment_, index, batch.candidates, batch.results);
    experiment_.evaluations += static_cast<uint64_t>(batch.results.size());
    if (training_)
      if (std::shared_ptr<TrainingWork> work = deferred_training_->take_training_work()) {
        // The io thread goes on serving the fleet meanwhile: nothing to excuse.
        training_->start(std::move(work), index, scheduler_.live_workers(), [this] { end_generation(); });
        return;
      }
  }
  end_generation();
}

void Master::end_generation() {
  experiment_.generation += 1;
  reporter_.generation_done(loop_seconds());
  if (ending_mid_training_) return;  // finish() writes the outputs
  if (experiment_.finished() && batches_.outstanding() == 0) {
    finish(0);
    return;
  }
  const uint32_t every = experiment_.config.output().checkpoint_every();
  if (every > 0 && experiment_.generation % every == 0) outputs_.set_checkpoint_due();
  // The next batch goes out before this generation's outputs are written, which the workers'
  // evaluations then hide; the checkpoint is the state of now, between generations.
  std::optional<checkpoint::Checkpoint> snapshot;
  if (outputs_.checkpoint_wanted()) snapshot = checkpoint_now();
  const uint64_t generation = experiment_.generation;
  refill();
  if (finished_) return;
  // A batch that completed within refill() (an empty one) has written newer outputs.
  if (experiment_.generation != generation) snapshot.reset();
  // Posted: the units just published reach in-process workers first (their deliveries are
  // handlers queued before this one), so the outputs are written while they evaluate.
  boost::asio::post(io_, [this, snapshot = std::move(snapshot)]() mutable {
    if (finished_) return;
    write_outputs(std::move(snapshot));
    if (outputs_.failed_too_long(now())) finish(kExitOutputFailed);
  });
}

void Master::tick() {
  tick_timer_.expires_after(std::chrono::microseconds(static_cast<int64_t>(kTickSeconds * 1e6)));
  tick_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || finished_) return;
    const double t = now();
    // A dead worker's units may be quarantined without any being re-queued.
    const int requeued = scheduler_.expire(t);
    if (drop_quarantined() || requeued > 0) dispatch();
    if (t >= next_progress_) {
      reporter_.progress(t);
      next_progress_ = t + experiment_.config.output().progress_period_s();
    }
    if (t >= next_status_) {
      roster_.update_warnings(t, scheduler_.workers_alive());
      publish_status();
      next_status_ = t + experiment_.config.output().status_period_s();
    }
    tick();
  });
}

void Master::report_transport_rejects() {
  const uint64_t on_reply = reply_bus_ ? reply_bus_->auth_rejected() : 0;
  reporter_.transport_rejects(bus_.auth_rejected() + on_reply, on_reply > 0 ? reply_bus_->last_auth_rejected_channel()
                                                                            : bus_.last_auth_rejected_channel());
}

void Master::publish_status() {
  report_transport_rejects();
  bus_.publish_message(channels_.status(), reporter_.status(run_id_, state_));
}

checkpoint::Checkpoint Master::checkpoint_now() {
  experiment_.loop_seconds = loop_seconds();
  return experiment_.to_checkpoint();
}

bool Master::write_outputs(std::optional<checkpoint::Checkpoint> snapshot) {
  TallyScope busy(busy_), writing(writing_outputs_);
  return outputs_.write(std::move(snapshot), [this] { return checkpoint_now(); }, experiment_.generation, now());
}

void Master::finish(int exit_code) {
  if (finished_) return;
  if (training_ && training_->running()) {
    // The generation's training ends here, so that the checkpoint holds trained agents.
    ending_mid_training_ = true;
    training_->complete_now();
    ending_mid_training_ = false;
  }
  finish_time_ = now();
  finished_ = true;
  loop_times_at_finish_ = loop_times();
  experiment_.emitter->set_keepalive(nullptr);
  if (variation_) variation_->stop();
  tick_timer_.cancel();
  backup_timer_.cancel();
  reporter_.progress(finish_time_);
  reporter_.finish();
  outputs_.set_checkpoint_due();
  close_outputs(exit_code);
}

void Master::close_outputs(int exit_code) {
  const bool written = write_outputs();
  // A completed run retries its last writes for as long as a running one would; a stopped
  // one has one try (its operator, or the failure itself, asked it to stop now).
  if (!written && exit_code == 0 && !give_up_ && !outputs_.failed_too_long(now())) {
    tick_timer_.expires_after(std::chrono::milliseconds(500));
    tick_timer_.async_wait([this, exit_code](const boost::system::error_code&) { close_outputs(exit_code); });
    return;
  }
  if (!written) {
    exit_code = kExitOutputFailed;
    failure_ = outputs_.failure(experiment_.generation);
  }
  state_ = exit_code == 0 ? qdwire::master_status_t::STATE_COMPLETED
                         : qdwire::master_status_t::STATE_INTERRUPTED;
  publish_status();
  announce_end(options_.final_status_repeats, exit_code);
}

void Master::announce_end(int repeats, int exit_code) {
  if (repeats <= 0) {
    if (on_finished) on_finished(exit_code);
    return;
  }
  tick_timer_.expires_after(
      std::chrono::microseconds(static_cast<int64_t>(options_.final_status_period_s * 1e6)));
  tick_timer_.async_wait([this, repeats, exit_code](const boost::system::error_code&) {
    publish_status();
    announce_end(repeats - 1, exit_code);
  });
}

void Master::interrupt(int signal_number) {
  if (finished_) {
    give_up_ = true;  // a second signal while the last writes are retried: stop retrying
    return;
  }
  if (!options_.quiet)
    std::cerr << "\n" << (signal_number == SIGINT ? "SIGINT" : "SIGTERM")
              << (options_.out_dir.empty() ? ": stopping at generation "
                                           : ": checkpointing generation ")
              << experiment_.generation << (options_.out_dir.empty() ? "\n" : " and stopping\n");
  finish(128 + signal_number);
}

LoopTimes Master::loop_times() const {
  LoopTimes t;
  t.master_busy_s = busy_.seconds;
  t.master_dispatch_s = dispatching_.seconds;
  t.master_outputs_s = writing_outputs_.seconds;
  return t;
}

RunSummary Master::summary() {
  report_transport_rejects();
  RunSummary s = reporter_.summary(loop_seconds() - loop_base_,
                                   state_ == qdwire::master_status_t::STATE_COMPLETED, failure_);
  if (variation_) s.variation = variation_->counts();
  if (training_) s.training = training_->counts();
  if (parents_) s.parents = parents_->counts();
  s.loop_times = finished_ ? loop_times_at_finish_ : loop_times();
  if (options_.local_worker_times) options_.local_worker_times(s.loop_times);
  return s;
}

}  // namespace qdfleet
