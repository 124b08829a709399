// What qd-top shows: the state of one fleet built from the messages it publishes (master
// STATUS, worker HEARTBEATs, and the traffic on the other channels), rendered as a plain
// text frame. No terminal, clock or network inside: the caller feeds messages with their
// receive time and asks for a frame at a given time, so a frame can be rendered from a
// recorded log as well as live.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "qdwire/master_status_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {

class FleetView {
 public:
  struct Options {
    double status_stale_s = 3.0;  // the master line says "stale" after this long
    double worker_lost_s = 5.0;   // a worker silent this long is shown as lost
    double worker_forget_s = 60;  // ... and dropped from the table after this long
  };

  explicit FleetView(std::string prefix = "QD") : FleetView(std::move(prefix), Options()) {}
  FleetView(std::string prefix, Options options);

  // Any message seen on the bus; `now_us` is its receive time (microseconds, any epoch as
  // long as render() uses the same). Decodes STATUS and HEARTBEAT messages (exactly, or
  // with a trailing HMAC tag) and counts the others by channel. Returns false for a
  // message of the fleet's channels that does not decode. Not thread-safe.
  bool on_message(const std::string& channel, const uint8_t* data, size_t size, int64_t now_us);
  void on_status(const qdwire::master_status_t& status, int64_t now_us);
  void on_heartbeat(const qdwire::worker_heartbeat_t& heartbeat, int64_t now_us);

  // The frame at `now_us`: master progress (generation, evaluations, eval/s, coverage,
  // QD score, max fitness, ETA), units and rejected messages by reason, one row per worker
  // (host, pid, threads, eval/s, in-flight units, free slots, busy share, last heartbeat),
  // and bus counters. Lines end with '\n'; at most 100 columns plus long reject reasons.
  std::string render(int64_t now_us) const;

  size_t workers() const { return workers_.size(); }
  // The last STATUS announced the end of the run.
  bool run_done() const { return status_ && status_->done; }
  uint64_t undecoded() const { return undecoded_; }

 private:
  struct Worker {
    qdwire::worker_heartbeat_t last;
    int64_t seen_us = 0;         // receive time of `last`
    double eval_per_s = -1;      // between the last two heartbeats (their own clock)
    double busy_share = -1;      // busy seconds per thread-second, same interval
  };
  std::string prefix_;
  Options options_;
  std::optional<qdwire::master_status_t> status_;
  int64_t status_seen_us_ = 0;
  std::map<std::string, Worker> workers_;
  std::map<std::string, uint64_t> channel_counts_;  // by channel kind: STATUS, WORK, ...
  uint64_t messages_ = 0;
  uint64_t undecoded_ = 0;
  uint64_t tagged_ = 0;
  int64_t first_us_ = 0, last_us_ = 0;
};

// 1234567 -> "1,234,567".
std::string group_thousands(long long v);

}  // namespace qdfleet
