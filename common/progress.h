// Human-facing output on stderr: one progress line that rewrites itself on a terminal and
// prints one line per update elsewhere (logs, CI), and rate-limited warnings.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace qdfleet {

class ProgressLine {
 public:
  ProgressLine();
  void update(const std::string& line);
  // Ends the rewritable line (a newline on a terminal).
  void finish();

 private:
  bool tty_;
  bool open_ = false;
  size_t last_width_ = 0;
};

// "1.23M", "45.6k", "789".
std::string format_count(double n);
// "12s", "3m04s", "2h05m".
std::string format_duration(double seconds);

// Warns at most once per `period` per key, adding how many were suppressed.
class RateLimitedLog {
 public:
  explicit RateLimitedLog(double period_s = 5.0) : period_s_(period_s) {}
  void warn(const std::string& key, const std::string& message);

 private:
  struct Entry {
    std::chrono::steady_clock::time_point last{};
    uint64_t suppressed = 0;
    bool seen = false;
  };
  double period_s_;
  std::map<std::string, Entry> entries_;
};

// Conditions that are wrong for as long as they last (no worker heard, two masters on one
// prefix, a key mismatch, ...): each is logged on stderr when it appears and again every
// `repeat_s` while it lasts, and listed for the STATUS or heartbeat message. Not thread-safe.
class ActiveWarnings {
 public:
  explicit ActiveWarnings(double repeat_s = 30.0) : log_(repeat_s) {}
  // The condition `key` holds now, described by `text`.
  void set(const std::string& key, const std::string& text);
  void clear(const std::string& key);
  // The texts of the conditions that hold, by key.
  std::vector<std::string> texts() const;
  // No stderr output (the conditions are still listed).
  void set_quiet(bool quiet) { quiet_ = quiet; }

 private:
  RateLimitedLog log_;
  std::map<std::string, std::string> active_;
  bool quiet_ = false;
};

}  // namespace qdfleet
