// Seconds on the monotonic clock, for durations the programs report.
#pragma once

#include <chrono>

namespace qdfleet {

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Seconds spent in the scopes of a TallyScope on it (one thread). A scope entered again
// inside another of the same tally counts once.
struct TimeTally {
  double seconds = 0;
  bool counting = false;
};

class TallyScope {
 public:
  explicit TallyScope(TimeTally& tally) : tally_(tally.counting ? nullptr : &tally) {
    if (tally_ == nullptr) return;
    tally_->counting = true;
    start_ = std::chrono::steady_clock::now();
  }
  ~TallyScope() {
    if (tally_ == nullptr) return;
    tally_->seconds += seconds_since(start_);
    tally_->counting = false;
  }
  TallyScope(const TallyScope&) = delete;
  TallyScope& operator=(const TallyScope&) = delete;

 private:
  TimeTally* tally_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace qdfleet
