// A fault-injecting layer under LcmBus::publish, for tests of the protocol: it drops,
// duplicates and reorders outgoing messages. The programs hand one to their bus when the
// environment variable QDFLEET_FAULTS is set, e.g.
// QDFLEET_FAULTS="drop=0.05,duplicate=0.1,reorder=0.1,seed=3" (add delay_ms=10 to make a
// worker slow). Kernel-level packet loss is tested with nftables.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/rng.h"

namespace qdfleet {

struct FaultRates {
  double drop = 0;
  double duplicate = 0;
  double reorder = 0;  // hold a message back until after the next one (or the next flush)
  double delay_ms = 0; // sleep before every publish: a slow machine or a slow link
  uint64_t seed = 1;
};

// Parses "key=value,..." (keys drop, duplicate, reorder, delay_ms, seed). Throws ConfigError.
FaultRates parse_fault_rates(const std::string& spec);

class FaultInjector {
 public:
  using Send = std::function<void(const std::string& channel, const uint8_t* data, size_t size)>;
  explicit FaultInjector(FaultRates rates);
  // From $QDFLEET_FAULTS, or null when unset or empty. Throws ConfigError on a bad value.
  static std::unique_ptr<FaultInjector> from_environment();

  // Thread-safe. Sends through `send` zero, one or two times, now or later.
  void publish(const std::string& channel, const uint8_t* data, size_t size, const Send& send);
  // Sends a held-back message, if any (called periodically so none is held forever).
  void flush(const Send& send);

 private:
  FaultRates rates_;
  std::mutex mutex_;
  Rng rng_;
  bool holding_ = false;
  std::string held_channel_;
  std::vector<uint8_t> held_;
};

}  // namespace qdfleet
