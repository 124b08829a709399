// Seconds on the monotonic clock, for durations the programs report.
#pragma once

#include <chrono>

namespace qdfleet {

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace qdfleet
