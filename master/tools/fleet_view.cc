#include "master/tools/fleet_view.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "common/progress.h"
#include "master/tools/wire_catalog.h"

namespace qdfleet {

std::string group_thousands(long long v) {
  const bool neg = v < 0;
  std::string digits = std::to_string(neg ? -(v + 1) + 1ULL : static_cast<unsigned long long>(v));
  std::string out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return neg ? "-" + out : out;
}

namespace {

// One "WARNING" line per text a master or worker reported (at most `n` of `texts`).
void print_warnings(std::ostream& os, const std::string& lead, int n, const std::vector<std::string>& texts) {
  for (int i = 0; i < std::min<int>(n, static_cast<int>(texts.size())); ++i) os << lead << texts[i] << "\n";
}

std::string rate(double per_s) {
  if (!(per_s >= 0) || !std::isfinite(per_s)) return "-";
  return group_thousands(std::llround(per_s));
}

std::string age(int64_t now_us, int64_t then_us) {
  char buf[32];
  const double s = std::max(0.0, (now_us - then_us) * 1e-6);
  if (s < 100) std::snprintf(buf, sizeof buf, "%.1fs ago", s);
  else return format_duration(s) + " ago";
  return buf;
}

std::string fit(std::string s, size_t width) {
  if (s.size() > width) s = s.substr(0, width - 1) + "~";
  return s;
}

}  // namespace

FleetView::FleetView(std::string prefix, Options options)
    : prefix_(std::move(prefix)), options_(options) {}

bool FleetView::on_message(const std::string& channel, const uint8_t* data, size_t size, int64_t now_us) {
  if (messages_ == 0) first_us_ = now_us;
  ++messages_;
  last_us_ = std::max(last_us_, now_us);
  const std::string head = prefix_ + "/";
  if (channel.compare(0, head.size(), head) != 0) {
    ++channel_counts_["other"];
    return true;
  }
  std::string kind = channel.substr(head.size());
  if (kind.compare(0, 5, "WORK/") == 0) kind = "WORK";
  ++channel_counts_[kind];

  WireType type = WireType::kUnknown;
  Decoded d = Decoded::kNo;
  if (kind == "STATUS") {
    qdwire::master_status_t s;
    d = decode_lenient(data, size, s);
    if (d != Decoded::kNo) on_status(s, now_us);
  } else if (kind == "HEARTBEAT") {
    qdwire::worker_heartbeat_t hb;
    d = decode_lenient(data, size, hb);
    if (d != Decoded::kNo) on_heartbeat(hb, now_us);
  } else {
    d = decode_any(data, size, &type);
  }
  if (d == Decoded::kNo) {
    ++undecoded_;
    return false;
  }
  if (d == Decoded::kTagged) ++tagged_;
  return true;
}

void FleetView::on_status(const qdwire::master_status_t& status, int64_t now_us) {
  status_ = status;
  status_seen_us_ = now_us;
}

void FleetView::on_heartbeat(const qdwire::worker_heartbeat_t& hb, int64_t now_us) {
  if (hb.worker_id.empty()) return;
  Worker& w = workers_[hb.worker_id];
  if (w.seen_us != 0 && hb.utime > w.last.utime) {
    const double dt = (hb.utime - w.last.utime) * 1e-6;
    if (hb.evaluations_done >= w.last.evaluations_done)
      w.eval_per_s = (hb.evaluations_done - w.last.evaluations_done) / dt;
    else
      w.eval_per_s = -1;  // the worker restarted its counters
    if (hb.threads > 0 && hb.busy_seconds >= w.last.busy_seconds)
      w.busy_share = std::min(1.0, (hb.busy_seconds - w.last.busy_seconds) / (dt * hb.threads));
  }
  w.last = hb;
  w.seen_us = now_us;
}

std::string FleetView::render(int64_t now_us) const {
  std::ostringstream os;
  char buf[256];
  os << "qd-top  " << prefix_ << "/*  ";
  if (!status_) {
    os << "no master STATUS yet\n";
  } else {
    const qdwire::master_status_t& s = *status_;
    const double since = (now_us - status_seen_us_) * 1e-6;
    std::string state = "running";
    if (s.done)
      state = s.state == qdwire::master_status_t::STATE_INTERRUPTED ? "interrupted, resumable" : "completed";
    if (!s.done && since > options_.status_stale_s) state = "stale, last status " + age(now_us, status_seen_us_);
    std::snprintf(buf, sizeof buf, "experiment %s  run %llx  epoch %d  [%s]\n", s.experiment.c_str(),
                  static_cast<unsigned long long>(s.run_id), s.epoch, state.c_str());
    os << buf;
    // Progress bar over the evaluation budget, when there is one.
    std::string budget, eta = "-";
    if (s.max_evaluations > 0) {
      const double f = std::clamp(static_cast<double>(s.evaluations) / s.max_evaluations, 0.0, 1.0);
      const int bar = 30, full = static_cast<int>(std::floor(f * bar));
      budget = " / " + group_thousands(s.max_evaluations) + "  [" + std::string(full, '#') +
               std::string(bar - full, '.') + "] ";
      std::snprintf(buf, sizeof buf, "%.1f%%", 100 * f);
      budget += buf;
      if (s.done) eta = "0s";
      else if (s.eval_per_s > 0) eta = format_duration((s.max_evaluations - s.evaluations) / s.eval_per_s);
    } else if (s.done) {
      eta = "0s";
    }
    os << "  generation " << group_thousands(s.generation) << "   evaluations " << group_thousands(s.evaluations)
       << budget << "\n";
    std::snprintf(buf, sizeof buf, "  eval/s %s   ETA %s   coverage %.2f%%   QD score %.6g   max fitness %.6g\n",
                  rate(s.eval_per_s).c_str(), eta.c_str(), s.coverage, s.qd_score, s.max_fitness);
    os << buf;
    std::snprintf(buf, sizeof buf, "  wire bytes per evaluation: %.0f to workers, %.0f back\n",
                  s.work_bytes_per_eval, s.result_bytes_per_eval);
    os << buf;
    std::snprintf(buf, sizeof buf,
                  "  workers %d alive   units in flight %d, queued %d, reissued %lld, duplicate results %lld, "
                  "quarantined %lld\n",
                  s.workers_alive, s.units_in_flight, s.units_queued, static_cast<long long>(s.units_reissued),
                  static_cast<long long>(s.results_duplicate), static_cast<long long>(s.units_quarantined));
    os << buf;
    os << "  rejected messages: " << group_thousands(s.messages_rejected);
    const int n = std::min<int>(s.n_reject_reasons, static_cast<int>(std::min(s.reject_reasons.size(),
                                                                                s.reject_counts.size())));
    if (n == 0) os << " (none)";
    os << "\n";
    std::vector<std::pair<int64_t, std::string>> reasons;
    for (int i = 0; i < n; ++i) reasons.emplace_back(s.reject_counts[i], s.reject_reasons[i]);
    std::sort(reasons.begin(), reasons.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    for (const auto& [count, reason] : reasons) {
      std::snprintf(buf, sizeof buf, "    %12s  %s\n", group_thousands(count).c_str(), reason.c_str());
      os << buf;
    }
    print_warnings(os, "  WARNING: ", s.n_warnings, s.warnings);
  }

  // Workers, sorted by id; forgotten after worker_forget_s of silence.
  std::vector<const std::pair<const std::string, Worker>*> rows;
  for (const auto& entry : workers_)
    if ((now_us - entry.second.seen_us) * 1e-6 <= options_.worker_forget_s) rows.push_back(&entry);
  int lost = 0;
  for (const auto* r : rows)
    if ((now_us - r->second.seen_us) * 1e-6 > options_.worker_lost_s) ++lost;
  os << "\nworkers: " << rows.size() - lost << " heard from";
  if (lost) os << ", " << lost << " lost";
  os << "\n";
  std::snprintf(buf, sizeof buf, "  %-16s %-14s %7s %3s %9s %9s %4s %5s %12s  %s\n", "ID", "HOST", "PID", "THR",
                "EVAL/S", "IN-FLIGHT", "FREE", "BUSY", "EVALUATIONS", "LAST HEARTBEAT");
  os << buf;
  for (const auto* r : rows) {
    const Worker& w = r->second;
    const qdwire::worker_heartbeat_t& hb = w.last;
    const bool is_lost = (now_us - w.seen_us) * 1e-6 > options_.worker_lost_s;
    std::string busy = "-";
    if (w.busy_share >= 0) {
      std::snprintf(buf, sizeof buf, "%.0f%%", 100 * w.busy_share);
      busy = buf;
    }
    const long long in_flight = std::max<long long>(0, hb.units_received - hb.units_done);
    std::snprintf(buf, sizeof buf, "  %-16s %-14s %7d %3d %9s %9lld %4d %5s %12s  %s%s\n",
                  fit(r->first, 16).c_str(), fit(hb.host, 14).c_str(), hb.pid, hb.threads,
                  is_lost ? "-" : rate(w.eval_per_s).c_str(), in_flight, hb.free_slots, busy.c_str(),
                  group_thousands(hb.evaluations_done).c_str(), is_lost ? "LOST, " : "",
                  age(now_us, w.seen_us).c_str());
    os << buf;
  }
  if (rows.empty()) os << "  (no heartbeats yet)\n";
  for (const auto* r : rows)
    print_warnings(os, "  WARNING from " + r->first + ": ", r->second.last.n_warnings, r->second.last.warnings);

  // Bus counters.
  os << "\nbus: " << group_thousands(static_cast<long long>(messages_)) << " messages";
  if (messages_ > 1 && last_us_ > first_us_) {
    std::snprintf(buf, sizeof buf, " (%.1f/s)", (messages_ - 1) / ((last_us_ - first_us_) * 1e-6));
    os << buf;
  }
  os << ", " << undecoded_ << " undecoded";
  if (tagged_) os << ", " << tagged_ << " with HMAC tag";
  const char* order[] = {"STATUS", "HEARTBEAT", "REQUEST", "WORK", "RESULT"};
  std::string per;
  for (const char* k : order) {
    const auto it = channel_counts_.find(k);
    if (it != channel_counts_.end()) per += std::string(per.empty() ? "" : "  ") + k + " " + std::to_string(it->second);
  }
  for (const auto& [k, n] : channel_counts_) {
    const std::string& name = k;  // (a lambda may not capture a structured binding in C++17)
    if (std::find_if(std::begin(order), std::end(order), [&](const char* o) { return name == o; }) == std::end(order))
      per += std::string(per.empty() ? "" : "  ") + k + " " + std::to_string(n);
  }
  if (!per.empty()) os << "\n  " << per;
  os << "\n";
  return os.str();
}

}  // namespace qdfleet
