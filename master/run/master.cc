#include "master/run/master.h"

#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "common/rng.h"
#include "master/run/checkpoint.h"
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
  return SchedulerOptions{c.lease_floor_s(), c.lease_factor(), c.worker_timeout_s(),
                          static_cast<int>(c.max_attempts())};
}

}  // namespace

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

int64_t episode_seed(uint64_t experiment_seed, uint64_t batch, int index) {
  const uint64_t key = derive_key(experiment_seed, static_cast<uint64_t>(Stream::kEpisode), batch);
  return static_cast<int64_t>(stream_value(key, static_cast<uint64_t>(index)) >> 1);
}

std::string json_counts(const std::map<std::string, uint64_t>& counts) {
  std::string out = "{";
  for (const auto& [name, n] : counts)
    out += (out.size() > 1 ? ",\"" : "\"") + name + "\":" + std::to_string(n);
  return out + "}";
}

std::string summary_json(const RunSummary& s) {
  std::ostringstream os;
  os << "{\"evaluations\":" << s.evaluations << ",\"generations\":" << s.generations
     << ",\"wall_s\":" << json_number(s.wall_s) << ",\"setup_s\":" << json_number(s.setup_s)
     << ",\"eval_per_s\":" << json_number(s.eval_per_s)
     << ",\"coverage\":" << json_number(s.metrics.coverage)
     << ",\"qd_score\":" << json_number(s.metrics.qd_score)
     << ",\"max_fitness\":" << json_number(s.metrics.max_fitness)
     << ",\"completed\":" << (s.completed ? "true" : "false")
     << ",\"units_reissued\":" << s.units_reissued << ",\"results_duplicate\":" << s.results_duplicate
     << ",\"quarantined\":" << s.quarantined
     << ",\"work_bytes_per_eval\":" << json_number(s.work_bytes_per_eval)
     << ",\"result_bytes_per_eval\":" << json_number(s.result_bytes_per_eval)
     << ",\"emitter_ask_s\":" << json_number(s.emitter_times.ask_s)
     << ",\"emitter_novelty_s\":" << json_number(s.emitter_times.novelty_s)
     << ",\"emitter_tell_s\":" << json_number(s.emitter_times.tell_s)
     << ",\"rejected\":" << json_counts(s.rejected) << "}";
  return os.str();
}

Master::Master(boost::asio::io_context& io, LcmBus& bus, Experiment& experiment,
               MasterOptions options)
    : io_(io),
      bus_(bus),
      exp_(experiment),
      options_(std::move(options)),
      channels_(experiment.config.channel_prefix()),
      run_id_(experiment.run_id != 0 ? experiment.run_id : new_run_id()),
      scheduler_(scheduler_options(experiment.config.scheduler()), run_id_),
      tick_timer_(io),
      clock_zero_(std::chrono::steady_clock::now()) {
  exp_.run_id = run_id_;
  async_ = exp_.config.scheduler().mode() == config::SchedulerConfig::ASYNCHRONOUS;
  exp_.config.task().SerializeToString(&task_bytes_);
  metrics_ = compute_metrics(*exp_.archive, exp_.spec.qd_offset);
}

double Master::now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_zero_).count();
}

double Master::loop_seconds() const {
  const double end = finished_ ? finish_time_ : now();
  return loop_base_ + (end - loop_start_);
}

void Master::start() {
  open_metrics_csv();
  bus_.subscribe(channels_.request(),
                 [this](const std::string&, const uint8_t* d, size_t n) { on_request(d, n); });
  bus_.subscribe(channels_.heartbeat(),
                 [this](const std::string&, const uint8_t* d, size_t n) { on_heartbeat(d, n); });
  bus_.subscribe(channels_.result(),
                 [this](const std::string&, const uint8_t* d, size_t n) { on_result(d, n); });
  loop_base_ = exp_.loop_seconds;
  loop_start_ = now();
  evaluations_at_start_ = exp_.evaluations;
  last_progress_time_ = loop_start_;
  last_progress_evals_ = exp_.evaluations;
  next_progress_ = loop_start_ + exp_.config.output().progress_period_s();
  publish_status(false);  // lets idle workers know at once that a run has started
  next_status_ = loop_start_ + exp_.config.output().status_period_s();
  tick();
  if (exp_.finished()) {
    finish(0);
    return;
  }
  next_batch_ = exp_.generation;
  refill();
}

void Master::reject(const std::string& reason) {
  ++rejected_[reason];
  log_.warn("reject:" + reason, "rejected a message: " + reason);
}

void Master::on_request(const uint8_t* data, size_t size) {
  qdwire::work_request_t req;
  if (!decode_exact(data, size, req) || req.worker_id.empty()) return reject("malformed request");
  scheduler_.on_credit(req.worker_id, req.run_id, req.free_slots, req.last_seq_received, -1, now());
  dispatch();
}

void Master::on_heartbeat(const uint8_t* data, size_t size) {
  qdwire::worker_heartbeat_t hb;
  if (!decode_exact(data, size, hb) || hb.worker_id.empty()) return reject("malformed heartbeat");
  scheduler_.on_credit(hb.worker_id, hb.run_id, hb.free_slots, hb.last_seq_received, hb.threads,
                       now());
  dispatch();
}

void Master::on_result(const uint8_t* data, size_t size) {
  qdwire::eval_result_t r;
  if (!decode_exact(data, size, r)) return reject("malformed result");
  if (r.run_id != run_id_ || r.epoch != static_cast<int32_t>(exp_.epoch))
    return reject("result from another run or epoch");
  const double t = now();
  const auto unit = units_.find(r.unit_id);
  if (unit == units_.end()) {
    // Not of a batch in flight: a late duplicate of an earlier one, or never issued.
    if (scheduler_.on_result(r.unit_id, r.worker_id, -1, t) == Scheduler::Outcome::kUnknown)
      reject("result for an unknown unit");
    return;
  }
  if (r.status != qdwire::eval_result_t::STATUS_OK) {
    log_.warn("failed:" + r.worker_id,
              "worker " + r.worker_id + " could not evaluate a unit: " + r.error);
    scheduler_.on_failure(r.unit_id, r.worker_id);
    drop_quarantined();
    dispatch();
    return;
  }
  const UnitSpan span = unit->second.span;
  const uint64_t index = unit->second.batch;
  const int d = exp_.spec.descriptor_dim;
  if (r.count != span.count || r.descriptor_dim != d ||
      r.n_descriptor_values != static_cast<int64_t>(r.count) * d ||
      static_cast<int>(r.fitness.size()) != r.count || static_cast<int>(r.valid.size()) != r.count)
    return reject("result with wrong sizes");
  if (scheduler_.on_result(r.unit_id, r.worker_id, r.eval_seconds, t) !=
      Scheduler::Outcome::kAccepted)
    return;  // a duplicate of a unit already answered (counted by the scheduler)
  result_bytes_ += size;
  Batch& batch = batches_.at(index);
  for (int i = 0; i < r.count; ++i) {
    const int j = span.first + i;
    batch.results.fitness[j] = r.fitness[i];
    for (int k = 0; k < d; ++k) batch.results.descriptors(k, j) = r.descriptors[i * d + k];
    batch.results.valid[j] = r.valid[i] ? 1 : 0;
  }
  if (async_) {
    // Steady state: this unit's candidates go into the archive now.
    exp_.emitter->tell(index, batch.candidates.slice(span.first, span.count),
                       batch.results.slice(span.first, span.count), *exp_.archive);
  }
  account(index, span.count);
  dispatch();
}

void Master::account(uint64_t index, int count) {
  Batch& batch = batches_.at(index);
  batch.remaining -= count;
  outstanding_ -= static_cast<uint64_t>(count);
  if (async_) exp_.evaluations += static_cast<uint64_t>(count);
  if (batch.remaining == 0) complete_batch(index);
}

int Master::unit_count_limit(int candidates) const {
  const int size = static_cast<int>(exp_.config.scheduler().unit_size());
  if (size > 0) return size;
  // One unit per worker thread: the fewest messages that still keep every thread busy.
  const int threads = std::max(1, scheduler_.total_threads());
  return std::max(1, (candidates + threads - 1) / threads);
}

void Master::refill() {
  const size_t in_flight =
      async_ ? std::max<uint32_t>(1, exp_.config.scheduler().async_batches_in_flight()) : 1;
  while (!finished_ && batches_.size() < in_flight) {
    const uint64_t remaining = exp_.remaining_evaluations();
    if (remaining <= outstanding_) break;
    new_batch(remaining - outstanding_);
  }
  dispatch();
}

void Master::new_batch(uint64_t budget) {
  // In synchronous mode the batch index is the generation number.
  const uint64_t index = next_batch_++;
  Batch& batch = batches_[index];
  batch.candidates = exp_.emitter->ask(index, *exp_.archive);
  if (static_cast<uint64_t>(batch.candidates.size()) > budget)
    batch.candidates.truncate(static_cast<int>(budget));
  const int n = batch.candidates.size();
  batch.seeds.resize(n);
  for (int i = 0; i < n; ++i) batch.seeds[i] = episode_seed(exp_.config.seed(), index, i);
  batch.results.fitness.setConstant(n, -std::numeric_limits<double>::infinity());
  batch.results.descriptors.setZero(exp_.spec.descriptor_dim, n);
  batch.results.valid.assign(n, 0);
  batch.remaining = n;
  outstanding_ += static_cast<uint64_t>(n);
  std::vector<UnitSpan> spans;
  const int overhead = 256 + static_cast<int>(task_bytes_.size());
  for (const CandidateSpan& c :
       split_into_units(batch.candidates, unit_count_limit(n),
                        static_cast<int>(exp_.config.scheduler().max_unit_bytes()), overhead)) {
    UnitSpan u{next_unit_id_++, c.first, c.count};
    units_[u.unit_id] = UnitRef{index, u};
    spans.push_back(u);
  }
  scheduler_.enqueue(spans);
  if (n == 0) complete_batch(index);
}

void Master::dispatch() {
  if (batches_.empty() || finished_) return;
  const std::vector<Assignment> assignments = scheduler_.assign(now());
  if (assignments.empty()) return;
  if (!loop_started_) {
    // Waiting for the first worker is start-up, not optimisation time.
    loop_started_ = true;
    const double t = now();
    exp_.setup_seconds += t - loop_start_;
    loop_start_ = t;
    last_progress_time_ = t;
  }
  qdwire::eval_batch_t unit;
  unit.run_id = run_id_;
  unit.epoch = static_cast<int32_t>(exp_.epoch);
  unit.task_config_size = static_cast<int32_t>(task_bytes_.size());
  unit.task_config.assign(task_bytes_.begin(), task_bytes_.end());
  const int g = exp_.spec.genotype_dim;
  unit.genotype_dim = g;
  std::unordered_map<int, int16_t> slot;  // batch base -> unit base
  for (const Assignment& a : assignments) {
    const UnitRef& ref = units_.at(a.unit.unit_id);
    const Batch& batch = batches_.at(ref.batch);
    const CandidateBatch& c = batch.candidates;
    unit.utime = utime_now();
    unit.generation = static_cast<int64_t>(ref.batch);
    unit.unit_id = a.unit.unit_id;
    unit.worker_seq = a.worker_seq;
    unit.first_index = a.unit.first;
    unit.count = a.unit.count;
    unit.base_index.resize(a.unit.count);
    unit.noise_scale.resize(a.unit.count);
    unit.noise_key.resize(a.unit.count);
    unit.bases.clear();
    slot.clear();
    for (int j = 0; j < a.unit.count; ++j) {
      const int i = a.unit.first + j;
      const int base = c.base_of(i);
      const auto [it, added] = slot.emplace(base, static_cast<int16_t>(slot.size()));
      if (added) unit.bases.insert(unit.bases.end(), c.base(base), c.base(base) + g);
      unit.base_index[j] = it->second;
      unit.noise_scale[j] = c.scale_of(i);
      unit.noise_key[j] = static_cast<int64_t>(c.noise_key_of(i));
    }
    unit.n_bases = static_cast<int32_t>(slot.size());
    unit.n_base_values = static_cast<int32_t>(unit.bases.size());
    unit.episode_seeds.assign(batch.seeds.begin() + a.unit.first,
                              batch.seeds.begin() + a.unit.first + a.unit.count);
    work_bytes_ += static_cast<uint64_t>(unit.getEncodedSize());
    bus_.publish_message(channels_.work(a.worker_id), unit);
  }
}

void Master::drop_quarantined() {
  for (const UnitSpan& u : scheduler_.take_quarantined()) {
    // Its candidates stay invalid (never inserted) and are counted, never silently lost.
    log_.warn("quarantine", "unit " + std::to_string(u.unit_id) + " (" + std::to_string(u.count) +
                                " candidates) failed " +
                                std::to_string(exp_.config.scheduler().max_attempts()) +
                                " times and is quarantined");
    exp_.quarantined += static_cast<uint64_t>(u.count);
    const auto ref = units_.find(u.unit_id);
    if (ref != units_.end()) account(ref->second.batch, u.count);
  }
}

void Master::complete_batch(uint64_t index) {
  auto node = batches_.extract(index);
  Batch& batch = node.mapped();
  for (auto it = units_.begin(); it != units_.end();) {
    if (it->second.batch == index) it = units_.erase(it);
    else ++it;
  }
  if (!async_) {
    exp_.emitter->tell(index, batch.candidates, batch.results, *exp_.archive);
    exp_.evaluations += static_cast<uint64_t>(batch.results.size());
  }
  exp_.generation += 1;
  metrics_ = compute_metrics(*exp_.archive, exp_.spec.qd_offset);
  append_metrics_row();
  if (exp_.finished() && outstanding_ == 0) {
    finish(0);
    return;
  }
  const uint32_t every = exp_.config.output().checkpoint_every();
  if (every > 0 && exp_.generation % every == 0) save_checkpoint();
  refill();
}

void Master::tick() {
  tick_timer_.expires_after(std::chrono::microseconds(static_cast<int64_t>(kTickSeconds * 1e6)));
  tick_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || finished_) return;
    const double t = now();
    if (scheduler_.expire(t) > 0) {
      drop_quarantined();
      dispatch();
    }
    if (t >= next_progress_) {
      print_progress();
      next_progress_ = t + exp_.config.output().progress_period_s();
    }
    if (t >= next_status_) {
      publish_status(false);
      next_status_ = t + exp_.config.output().status_period_s();
    }
    tick();
  });
}

void Master::count_transport_rejects() {
  const uint64_t auth = bus_.auth_rejected();
  if (auth == 0) return;
  uint64_t& known = rejected_["missing or wrong HMAC"];
  if (auth > known) log_.warn("reject:hmac", "dropped messages without a valid HMAC tag");
  known = auth;
}

void Master::publish_status(bool done) {
  count_transport_rejects();
  qdwire::master_status_t s;
  s.utime = utime_now();
  s.run_id = run_id_;
  s.epoch = static_cast<int32_t>(exp_.epoch);
  s.experiment = exp_.config.name();
  s.generation = static_cast<int64_t>(exp_.generation);
  s.evaluations = static_cast<int64_t>(exp_.evaluations);
  s.max_evaluations = static_cast<int64_t>(exp_.config.budget().max_evaluations());
  s.eval_per_s = recent_rate_;
  s.work_bytes_per_eval = per_evaluation(work_bytes_);
  s.result_bytes_per_eval = per_evaluation(result_bytes_);
  s.coverage = metrics_.coverage;
  s.qd_score = metrics_.qd_score;
  s.max_fitness = std::isfinite(metrics_.max_fitness) ? metrics_.max_fitness : 0.0;
  s.workers_alive = scheduler_.workers_alive();
  s.units_in_flight = scheduler_.in_flight();
  s.units_queued = scheduler_.queued();
  s.units_reissued = static_cast<int64_t>(scheduler_.reissued());
  s.results_duplicate = static_cast<int64_t>(scheduler_.duplicates());
  s.units_quarantined = static_cast<int64_t>(scheduler_.quarantined());
  s.messages_rejected = 0;
  for (const auto& [reason, n] : rejected_) {
    s.reject_reasons.push_back(reason);
    s.reject_counts.push_back(static_cast<int64_t>(n));
    s.messages_rejected += static_cast<int64_t>(n);
  }
  s.n_reject_reasons = static_cast<int32_t>(s.reject_reasons.size());
  s.done = done;
  bus_.publish_message(channels_.status(), s);
}

double Master::per_evaluation(uint64_t bytes) const {
  const uint64_t evals = exp_.evaluations - evaluations_at_start_;
  return evals > 0 ? static_cast<double>(bytes) / static_cast<double>(evals) : 0.0;
}

void Master::print_progress() {
  const double t = now();
  const double dt = t - last_progress_time_;
  if (dt > 0) recent_rate_ = static_cast<double>(exp_.evaluations - last_progress_evals_) / dt;
  last_progress_time_ = t;
  last_progress_evals_ = exp_.evaluations;
  if (options_.quiet) return;
  const uint64_t max_e = exp_.config.budget().max_evaluations();
  char buf[320];
  std::string evals = format_count(static_cast<double>(exp_.evaluations));
  if (max_e > 0) evals += "/" + format_count(static_cast<double>(max_e));
  std::string eta = "?";
  if (max_e > 0 && recent_rate_ > 0)
    eta = format_duration(static_cast<double>(max_e - std::min(max_e, exp_.evaluations)) / recent_rate_);
  std::snprintf(buf, sizeof buf,
                "gen %llu | evals %s | %s eval/s | coverage %.2f%% | qd %.4g | max %.4g | "
                "workers %d (%d threads) | ETA %s",
                static_cast<unsigned long long>(exp_.generation), evals.c_str(),
                format_count(recent_rate_).c_str(), metrics_.coverage, metrics_.qd_score,
                metrics_.max_fitness, scheduler_.workers_alive(), scheduler_.total_threads(),
                eta.c_str());
  std::string line = buf;
  if (scheduler_.workers_alive() == 0) line += " (waiting for workers)";
  progress_.update(line);
}

void Master::open_metrics_csv() {
  if (options_.out_dir.empty()) return;
  const std::string path = options_.out_dir + "/metrics.csv";
  std::vector<std::string> kept;
  if (exp_.epoch > 0) {
    // Resume: keep the rows up to the checkpoint; later ones are recomputed identically.
    std::ifstream in(path);
    std::string row;
    std::getline(in, row);  // header
    while (std::getline(in, row)) {
      const unsigned long long gen = std::strtoull(row.c_str(), nullptr, 10);
      if (gen <= exp_.generation && !row.empty()) kept.push_back(row);
    }
  }
  metrics_csv_.open(path, std::ios::trunc);
  if (!metrics_csv_) throw std::runtime_error("cannot write " + path);
  metrics_csv_ << "generation,evaluations,wall_s,loop_s,eval_per_s,coverage,qd_score,max_fitness,"
                  "work_bytes_per_eval,result_bytes_per_eval\n";
  for (const auto& row : kept) metrics_csv_ << row << "\n";
  metrics_csv_.flush();
}

void Master::append_metrics_row() {
  if (!metrics_csv_.is_open()) return;
  const double loop = loop_seconds();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                    options_.process_start).count();
  char buf[320];
  std::snprintf(buf, sizeof buf, "%llu,%llu,%.6f,%.6f,%.3f,%.6f,%.10g,%.10g,%.1f,%.1f\n",
                static_cast<unsigned long long>(exp_.generation),
                static_cast<unsigned long long>(exp_.evaluations), wall, loop,
                loop > 0 ? static_cast<double>(exp_.evaluations) / loop : 0.0, metrics_.coverage,
                metrics_.qd_score, metrics_.max_fitness, per_evaluation(work_bytes_),
                per_evaluation(result_bytes_));
  metrics_csv_ << buf;
  // Slow generations (physics tasks) should be visible in the file as they finish; fast
  // ones are flushed at most twice a second.
  const double t = now();
  if (t - last_csv_flush_ >= 0.5) {
    metrics_csv_.flush();
    last_csv_flush_ = t;
  }
}

void Master::save_checkpoint() {
  if (options_.out_dir.empty()) return;
  exp_.loop_seconds = loop_seconds();
  metrics_csv_.flush();
  write_checkpoint(exp_.to_checkpoint(), options_.out_dir + "/checkpoint.pb");
}

void Master::finish(int exit_code) {
  if (finished_) return;
  finish_time_ = now();
  finished_ = true;
  completed_ = exit_code == 0;
  tick_timer_.cancel();
  print_progress();
  progress_.finish();
  save_checkpoint();
  metrics_csv_.flush();
  publish_status(true);
  if (on_finished) on_finished(exit_code);
}

void Master::interrupt(int signal_number) {
  if (finished_) return;
  if (!options_.quiet)
    std::cerr << "\n" << (signal_number == SIGINT ? "SIGINT" : "SIGTERM")
              << (options_.out_dir.empty() ? ": stopping at generation "
                                           : ": checkpointing generation ")
              << exp_.generation << (options_.out_dir.empty() ? "\n" : " and stopping\n");
  finish(128 + signal_number);
}

RunSummary Master::summary() {
  count_transport_rejects();
  RunSummary s;
  s.evaluations = exp_.evaluations;
  s.generations = exp_.generation;
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                           options_.process_start).count();
  s.setup_s = exp_.setup_seconds;
  const double loop = loop_seconds() - loop_base_;
  s.eval_per_s = loop > 0 ? static_cast<double>(exp_.evaluations - evaluations_at_start_) / loop : 0;
  s.metrics = metrics_;
  s.completed = completed_;
  s.units_reissued = scheduler_.reissued();
  s.results_duplicate = scheduler_.duplicates();
  s.quarantined = exp_.quarantined;
  s.work_bytes_per_eval = per_evaluation(work_bytes_);
  s.result_bytes_per_eval = per_evaluation(result_bytes_);
  s.emitter_times = exp_.emitter->times();
  s.rejected = rejected_;
  return s;
}

}  // namespace qdfleet
