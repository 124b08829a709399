#include "worker/unit_watchdog.h"

namespace qdfleet {

void UnitWatchdog::started(const qdwire::eval_batch_t& unit) {
  std::lock_guard<std::mutex> lock(mutex_);
  Running& running = running_[std::this_thread::get_id()];
  running.since = std::chrono::steady_clock::now();
  running.unit.run_id = unit.run_id;
  running.unit.epoch = unit.epoch;
  running.unit.unit_id = unit.unit_id;
  running.unit.reply_address = unit.reply_address;
}

void UnitWatchdog::finished() {
  std::lock_guard<std::mutex> lock(mutex_);
  running_.erase(std::this_thread::get_id());
}

bool UnitWatchdog::idle() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_.empty();
}

std::optional<UnitWatchdog::Hung> UnitWatchdog::hung() const {
  if (timeout_s_ <= 0) return std::nullopt;
  const auto now = std::chrono::steady_clock::now();
  Hung longest;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [thread, r] : running_) {
    const double s = std::chrono::duration<double>(now - r.since).count();
    if (s > timeout_s_ && s > longest.seconds) longest = {r.unit, s};
  }
  if (longest.seconds == 0) return std::nullopt;
  return longest;
}

}  // namespace qdfleet
