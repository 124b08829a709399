#include "master/run/run_reporter.h"

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "common/clock.h"
#include "common/wire/transport.h"
#include "master/run/json.h"

namespace qdfleet {

std::string summary_json(const RunSummary& s) {
  std::ostringstream os;
  os << "{\"evaluations\":" << s.evaluations << ",\"paper_evaluations\":" << s.paper_evaluations
     << ",\"environment_steps\":" << s.environment_steps
     << ",\"generations\":" << s.generations
     << ",\"wall_s\":" << json_number(s.wall_s) << ",\"setup_s\":" << json_number(s.setup_s)
     << ",\"eval_per_s\":" << json_number(s.eval_per_s)
     << ",\"coverage\":" << json_number(s.metrics.coverage)
     << ",\"qd_score\":" << json_number(s.metrics.qd_score)
     << ",\"max_fitness\":" << json_number(s.metrics.max_fitness)
     << ",\"completed\":" << (s.completed ? "true" : "false")
     << ",\"error\":" << (s.error.empty() ? "null" : json_string(s.error))
     << ",\"units_reissued\":" << s.units_reissued << ",\"results_duplicate\":" << s.results_duplicate
     << ",\"quarantined\":" << s.quarantined << ",\"workers_lost\":" << s.workers_lost
     << ",\"units_reissued_worker_lost\":" << s.units_reissued_worker_lost
     << ",\"units_reissued_lease_expired\":" << s.units_reissued_lease_expired
     << ",\"units_backed_up\":" << s.units_backed_up
     << ",\"work_bytes_per_eval\":" << json_number(s.work_bytes_per_eval)
     << ",\"result_bytes_per_eval\":" << json_number(s.result_bytes_per_eval)
     << ",\"results_via_reply_address\":" << s.results_via_reply_address
     << ",\"parents_announced\":" << s.parents.announced << ",\"parents_as_recipes\":" << s.parents.recipes
     << ",\"parents_recipes_repeated\":" << s.parents.recipes_repeated
     << ",\"parents_repeated\":" << s.parents.repeated
     << ",\"parent_requests_unknown\":" << s.parents.unknown
     << ",\"parent_bytes\":" << s.parents.bytes
     << ",\"emitter_ask_s\":" << json_number(s.emitter_times.ask_s)
     << ",\"emitter_novelty_s\":" << json_number(s.emitter_times.novelty_s)
     << ",\"emitter_training_s\":" << json_number(s.emitter_times.training_s)
     << ",\"emitter_tell_s\":" << json_number(s.emitter_times.tell_s)
     << ",\"master_busy_s\":" << json_number(s.loop_times.master_busy_s)
     << ",\"master_dispatch_s\":" << json_number(s.loop_times.master_dispatch_s)
     << ",\"master_outputs_s\":" << json_number(s.loop_times.master_outputs_s)
     << ",\"worker_variation_s\":" << json_number(s.loop_times.worker_variation_s)
     << ",\"worker_evaluation_s\":" << json_number(s.loop_times.worker_evaluation_s)
     << ",\"master_evaluating_s\":" << json_number(s.loop_times.master_evaluating_s)
     << ",\"pg_children_by_workers\":" << s.variation.by_workers
     << ",\"pg_children_by_master\":" << s.variation.by_master
     << ",\"pg_children_taken_over\":" << s.variation.taken_over
     << ",\"pg_variation_units\":" << s.variation.units << ",\"pg_variation_stale\":" << s.variation.stale
     << ",\"pg_chunks_republished\":" << s.variation.republished
     << ",\"pg_variation_s\":" << json_number(s.variation.seconds)
     << ",\"agents_trained_by_workers\":" << s.training.by_workers
     << ",\"agents_trained_by_master\":" << s.training.by_master
     << ",\"agents_taken_over\":" << s.training.taken_over << ",\"train_units\":" << s.training.units
     << ",\"train_stale\":" << s.training.stale << ",\"train_bytes_sent\":" << s.training.bytes_sent
     << ",\"train_buffers_whole\":" << s.training.buffers_whole
     << ",\"train_buffers_updated\":" << s.training.buffers_updated
     << ",\"training_s\":" << json_number(s.training.seconds)
     << ",\"rejected\":" << json_counts(s.rejected) << "}";
  return os.str();
}

RunReporter::RunReporter(const Experiment& experiment, const Scheduler& scheduler,
                         MasterOptions options)
    : experiment_(experiment),
      scheduler_(scheduler),
      options_(std::move(options)),
      metrics_(compute_metrics(*experiment.archive, experiment.spec.qd_offset)) {
  warnings_.set_quiet(options_.quiet);
}

void RunReporter::start(double now) {
  evaluations_at_start_ = experiment_.evaluations;
  last_progress_time_ = now;
  last_progress_evals_ = experiment_.evaluations;
  last_progress_steps_ = experiment_.environment_steps;
  if (options_.out_dir.empty()) return;
  const std::string path = options_.out_dir + "/metrics.csv";
  const std::string header =
      "generation,evaluations,wall_s,loop_s,eval_per_s,coverage,qd_score,max_fitness,"
      "work_bytes_per_eval,result_bytes_per_eval,paper_evaluations,environment_steps\n";
  std::string content = header;
  if (experiment_.epoch > 0) {
    // Whole rows up to the checkpoint (a row cut by a crash has fewer fields).
    const auto fields = [](const std::string& row) { return std::count(row.begin(), row.end(), ',') + 1; };
    const auto wanted = fields(header.substr(0, header.size() - 1));
    std::ifstream in(path);
    std::string row;
    std::getline(in, row);  // header
    while (std::getline(in, row)) {
      const unsigned long long gen = std::strtoull(row.c_str(), nullptr, 10);
      if (gen <= experiment_.generation && fields(row) == wanted) content += row + "\n";
    }
  }
  write_file_atomically(path, content);
  metrics_csv_.open(path);
}

void RunReporter::reject(const std::string& reason) {
  ++rejected_[reason];
  log_.warn("reject:" + reason, "rejected a message: " + reason);
}

void RunReporter::warn(const std::string& key, const std::string& message) { log_.warn(key, message); }

void RunReporter::transport_rejects(uint64_t auth_rejected, const std::string& last_channel) {
  if (auth_rejected == 0) return;
  uint64_t& known = rejected_["missing or wrong HMAC"];
  // A warning while they keep coming (a worker with another key, or a forger).
  if (auth_rejected > known)
    warnings_.set("hmac", "dropped " + std::to_string(auth_rejected) +
                              " messages without a valid HMAC tag (the last on " + last_channel +
                              "): do the workers use this master's --key-file?");
  else
    warnings_.clear("hmac");
  known = auth_rejected;
}

double RunReporter::per_evaluation(uint64_t bytes) const {
  const uint64_t evals = experiment_.evaluations - evaluations_at_start_;
  return evals > 0 ? static_cast<double>(bytes) / static_cast<double>(evals) : 0.0;
}

double RunReporter::wall_seconds() const { return seconds_since(options_.process_start); }

void RunReporter::generation_done(double loop_s) {
  metrics_ = compute_metrics(*experiment_.archive, experiment_.spec.qd_offset);
  if (!metrics_csv_.is_open()) return;
  char buf[320];
  std::snprintf(buf, sizeof buf, "%llu,%llu,%.6f,%.6f,%.3f,%.6f,%.10g,%.10g,%.1f,%.1f,%llu,%llu\n",
                static_cast<unsigned long long>(experiment_.generation),
                static_cast<unsigned long long>(experiment_.evaluations), wall_seconds(), loop_s,
                loop_s > 0 ? static_cast<double>(experiment_.evaluations) / loop_s : 0.0, metrics_.coverage,
                metrics_.qd_score, metrics_.max_fitness, per_evaluation(work_bytes_),
                per_evaluation(result_bytes_),
                static_cast<unsigned long long>(experiment_.paper_evaluations),
                static_cast<unsigned long long>(experiment_.environment_steps));
  metrics_csv_.append(buf);
}

bool RunReporter::write_metrics() { return !metrics_csv_.is_open() || metrics_csv_.write(); }

void RunReporter::progress(double now) {
  const double dt = now - last_progress_time_;
  if (dt > 0) {
    recent_rate_ = static_cast<double>(experiment_.evaluations - last_progress_evals_) / dt;
    recent_step_rate_ = static_cast<double>(experiment_.environment_steps - last_progress_steps_) / dt;
  }
  last_progress_time_ = now;
  last_progress_evals_ = experiment_.evaluations;
  last_progress_steps_ = experiment_.environment_steps;
  if (options_.quiet) return;
  const uint64_t max_e = experiment_.config.budget().max_evaluations();
  const uint64_t max_s = experiment_.config.budget().max_environment_steps();
  char buf[320];
  std::string evals = format_count(static_cast<double>(experiment_.evaluations));
  if (max_e > 0) evals += "/" + format_count(static_cast<double>(max_e));
  if (max_s > 0)
    evals += " | steps " + format_count(static_cast<double>(experiment_.environment_steps)) + "/" +
             format_count(static_cast<double>(max_s));
  // The sooner of the two bounds.
  double left_s = HUGE_VAL;
  if (max_e > 0 && recent_rate_ > 0)
    left_s = static_cast<double>(max_e - std::min(max_e, experiment_.evaluations)) / recent_rate_;
  if (max_s > 0 && recent_step_rate_ > 0)
    left_s = std::min(left_s, static_cast<double>(max_s - std::min(max_s, experiment_.environment_steps)) /
                                  recent_step_rate_);
  const std::string eta = std::isfinite(left_s) ? format_duration(left_s) : "?";
  std::snprintf(buf, sizeof buf,
                "gen %llu | evals %s | %s eval/s | coverage %.2f%% | qd %.4g | max %.4g | "
                "workers %d (%d threads) | ETA %s",
                static_cast<unsigned long long>(experiment_.generation), evals.c_str(),
                format_count(recent_rate_).c_str(), metrics_.coverage, metrics_.qd_score,
                metrics_.max_fitness, scheduler_.workers_alive(), scheduler_.total_threads(),
                eta.c_str());
  std::string line = buf;
  if (scheduler_.workers_alive() == 0) line += " (waiting for workers)";
  if (const int lacking = scheduler_.workers_without_task())
    line += " (" + std::to_string(lacking) + " without this run's task: no units)";
  progress_.update(line);
}

qdwire::master_status_t RunReporter::status(int64_t run_id, int8_t state) const {
  qdwire::master_status_t s;
  s.utime = utime_now();
  s.run_id = run_id;
  s.epoch = static_cast<int32_t>(experiment_.epoch);
  s.experiment = experiment_.config.name();
  s.generation = static_cast<int64_t>(experiment_.generation);
  s.evaluations = static_cast<int64_t>(experiment_.evaluations);
  s.max_evaluations = static_cast<int64_t>(experiment_.config.budget().max_evaluations());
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
  s.done = state != qdwire::master_status_t::STATE_RUNNING;
  s.state = state;
  s.warnings = warnings_.texts();
  s.n_warnings = static_cast<int32_t>(s.warnings.size());
  return s;
}

void RunReporter::finish() { progress_.finish(); }

RunSummary RunReporter::summary(double loop_s_this_epoch, bool completed,
                                const std::string& error) const {
  RunSummary s;
  s.evaluations = experiment_.evaluations;
  s.paper_evaluations = experiment_.paper_evaluations;
  s.environment_steps = experiment_.environment_steps;
  s.generations = experiment_.generation;
  s.wall_s = wall_seconds();
  s.setup_s = experiment_.setup_seconds;
  s.eval_per_s = loop_s_this_epoch > 0
                     ? static_cast<double>(experiment_.evaluations - evaluations_at_start_) / loop_s_this_epoch
                     : 0;
  s.metrics = metrics_;
  s.completed = completed;
  s.error = error;
  s.units_reissued = scheduler_.reissued();
  s.units_reissued_worker_lost = scheduler_.reissued_worker_lost();
  s.units_reissued_lease_expired = scheduler_.reissued_lease_expired();
  s.units_backed_up = scheduler_.backups();
  s.workers_lost = scheduler_.workers_lost();
  s.results_duplicate = scheduler_.duplicates();
  s.quarantined = experiment_.quarantined;
  s.work_bytes_per_eval = per_evaluation(work_bytes_);
  s.result_bytes_per_eval = per_evaluation(result_bytes_);
  s.results_via_reply_address = results_via_reply_address_;
  s.emitter_times = experiment_.emitter->times();
  s.rejected = rejected_;
  return s;
}

}  // namespace qdfleet
