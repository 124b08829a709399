#include "common/wire/fault_injection.h"

#include <chrono>
#include <cstdlib>
#include <thread>
#include <sstream>

#include "common/config_error.h"

namespace qdfleet {

FaultRates parse_fault_rates(const std::string& spec) {
  FaultRates r;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw ConfigError("QDFLEET_FAULTS: expected key=value, got '" + item + "'");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    char* end = nullptr;
    const double x = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || !(x >= 0))
      throw ConfigError("QDFLEET_FAULTS: bad value for " + key + ": '" + value + "'");
    if (key == "seed") {
      r.seed = static_cast<uint64_t>(x);
      continue;
    }
    if (key == "delay_ms") {
      r.delay_ms = x;
      continue;
    }
    if (x > 1) throw ConfigError("QDFLEET_FAULTS: " + key + " must be a probability in [0, 1]");
    if (key == "drop") r.drop = x;
    else if (key == "duplicate") r.duplicate = x;
    else if (key == "reorder") r.reorder = x;
    else throw ConfigError("QDFLEET_FAULTS: unknown key '" + key + "' (drop, duplicate, reorder, delay_ms, seed)");
  }
  return r;
}

FaultInjector::FaultInjector(FaultRates rates) : rates_(rates), rng_(derive_key(rates.seed, 0xFA17)) {}

std::unique_ptr<FaultInjector> FaultInjector::from_environment() {
  const char* spec = std::getenv("QDFLEET_FAULTS");
  if (spec == nullptr || *spec == '\0') return nullptr;
  return std::make_unique<FaultInjector>(parse_fault_rates(spec));
}

void FaultInjector::publish(const std::string& channel, const uint8_t* data, size_t size,
                            const Send& send) {
  if (rates_.delay_ms > 0)
    std::this_thread::sleep_for(std::chrono::microseconds(static_cast<int64_t>(rates_.delay_ms * 1000)));
  std::lock_guard<std::mutex> lock(mutex_);
  if (rng_.uniform() < rates_.drop) return;
  const bool twice = rng_.uniform() < rates_.duplicate;
  if (!holding_ && rng_.uniform() < rates_.reorder) {
    holding_ = true;
    held_channel_ = channel;
    held_.assign(data, data + size);
    if (twice) send(channel, data, size);
    return;
  }
  send(channel, data, size);
  if (twice) send(channel, data, size);
  if (holding_) {
    holding_ = false;
    send(held_channel_, held_.data(), held_.size());
  }
}

void FaultInjector::flush(const Send& send) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!holding_) return;
  holding_ = false;
  send(held_channel_, held_.data(), held_.size());
}

}  // namespace qdfleet
