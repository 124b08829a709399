#include "worker/reply_buses.h"

#include <stdexcept>

#include "common/wire/own_address.h"

namespace qdfleet {

void ReplyBuses::open(const std::string& address) {
  if (address.empty() || !enabled_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (buses_.count(address) > 0 || buses_.size() >= kMaxBuses) return;
  std::unique_ptr<LcmBus>& bus = buses_[address];
  const std::string url = url_at(shared_.url(), address);  // "" on memq: one process, no addresses
  if (url.empty()) return;
  try {
    bus = shared_.open_like(url, LcmBus::Mode::kSendOnly);
  } catch (const std::runtime_error& e) {
    warn_("reply-address", "cannot send to the reply address " + address + " (" + e.what() +
                               "): answering on the shared group");
  }
}

LcmBus& ReplyBuses::bus_for(const std::string& address) {
  if (address.empty()) return shared_;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = buses_.find(address);
  if (it == buses_.end() || !it->second) return shared_;
  ++replies_sent_;
  return *it->second;
}

void ReplyBuses::stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [address, bus] : buses_)
    if (bus) bus->stop();
}

}  // namespace qdfleet
