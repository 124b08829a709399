// The send-only buses a worker answers on: one to each reply address its units name (the
// master's own address, common/wire/own_address.h), so that no other worker receives its
// results and requests, at most kMaxBuses of them; the shared bus otherwise. Thread-safe:
// opened on the io thread, used by the pool's threads.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "common/wire/transport.h"

namespace qdfleet {

class ReplyBuses {
 public:
  static constexpr size_t kMaxBuses = 4;
  // shared: the bus to fall back on; enabled: whether reply addresses are used at all;
  // warn: hears why one could not be opened.
  ReplyBuses(LcmBus& shared, bool enabled, std::function<void(const std::string& key, const std::string& text)> warn)
      : shared_(shared), enabled_(enabled), warn_(std::move(warn)) {}

  // Opens the bus to `address`, if it has none yet (io thread; "" names the shared group).
  void open(const std::string& address);
  // The bus to answer on for this reply address: its own, else the shared one.
  LcmBus& bus_for(const std::string& address);
  void stop();
  int64_t replies_sent() const { return replies_sent_; }  // on a reply address's bus

 private:
  LcmBus& shared_;
  const bool enabled_;
  std::function<void(const std::string&, const std::string&)> warn_;
  std::mutex mutex_;
  std::map<std::string, std::unique_ptr<LcmBus>> buses_;  // null: that one could not be opened
  std::atomic<int64_t> replies_sent_{0};
};

}  // namespace qdfleet
