#include "master/run/fleet_routes.h"

#include <iterator>

#include "common/wire/own_address.h"

namespace qdfleet {

bool RouteTable::heard(const std::string& worker, const std::string& address, int64_t run_id, int64_t last_seq,
                       double now) {
  Route& r = routes_[worker];
  if (address != r.address) {  // new, or restarted with another address: start over
    r = Route{};
    r.address = address;
  }
  r.last_heard = now;
  if (r.address.empty() || r.shared || r.confirmed || r.first_seq == 0) return false;
  if (run_id == run_id_ && last_seq >= r.first_seq) {
    r.confirmed = true;
    return false;
  }
  if (now - r.first_sent < kConfirmSeconds) return false;
  r.shared = true;  // until it announces another address
  return true;
}

const std::string& RouteTable::address_for(const std::string& worker) const {
  static const std::string kShared;
  const auto it = routes_.find(worker);
  return it == routes_.end() || it->second.shared ? kShared : it->second.address;
}

void RouteTable::sent(const std::string& worker, int64_t seq, double now) {
  const auto it = routes_.find(worker);
  if (it == routes_.end() || it->second.address.empty() || it->second.shared || it->second.first_seq != 0) return;
  it->second.first_seq = seq;
  it->second.first_sent = now;
}

void RouteTable::use_shared(const std::string& worker) {
  const auto it = routes_.find(worker);
  if (it != routes_.end()) it->second.shared = true;
}

void RouteTable::forget_silent(double now) {
  for (auto r = routes_.begin(); r != routes_.end();)
    r = now - r->second.last_heard > kForgetSeconds ? routes_.erase(r) : std::next(r);
}

bool RouteTable::routes_to(const std::string& address) const {
  for (const auto& [worker, r] : routes_)
    if (!r.shared && r.address == address) return true;
  return false;
}

bool RouteTable::heard_replies(const std::string& worker, int64_t replies_sent, double now) {
  const auto it = routes_.find(worker);
  if (it == routes_.end()) return false;
  Route& r = it->second;
  if (r.replies_baseline < 0) r.replies_baseline = replies_sent;
  if (r.reply_heard || r.replies_shared || replies_sent - r.replies_baseline < kMinUnheardReplies) return false;
  if (r.replies_unheard_since < 0) r.replies_unheard_since = now;
  if (now - r.replies_unheard_since < kConfirmSeconds) return false;
  r.replies_shared = true;
  return true;
}

void RouteTable::heard_reply(const std::string& worker) {
  const auto it = routes_.find(worker);
  if (it != routes_.end()) it->second.reply_heard = true;
}

bool RouteTable::replies_to_master(const std::string& worker) const {
  const auto it = routes_.find(worker);
  return it == routes_.end() || !it->second.replies_shared;
}

FleetRoutes::FleetRoutes(LcmBus& shared, int64_t run_id, bool enabled)
    : shared_(shared), enabled_(enabled && shared.url().rfind("udpm://", 0) == 0), table_(run_id) {}

bool FleetRoutes::heard(const std::string& worker, const std::string& address, int64_t run_id, int64_t last_seq,
                        double now) {
  if (!enabled_) return false;
  const bool moved = table_.heard(worker, address, run_id, last_seq, now);
  const std::string to = table_.address_for(worker);
  if (to.empty() || buses_.count(to) > 0) return moved;
  if (buses_.size() >= kMaxBuses) {
    table_.forget_silent(now);
    for (auto b = buses_.begin(); b != buses_.end();)
      b = table_.routes_to(b->first) ? std::next(b) : buses_.erase(b);
  }
  if (buses_.size() >= kMaxBuses) {
    table_.use_shared(worker);
    return moved;
  }
  buses_.emplace(to, shared_.open_like(url_at(shared_.url(), to), LcmBus::Mode::kSendOnly));
  return moved;
}

const std::string& FleetRoutes::reply_address_for(const std::string& worker) const {
  static const std::string kShared;
  return reply_address_.empty() || !table_.replies_to_master(worker) ? kShared : reply_address_;
}

LcmBus& FleetRoutes::bus_for(const std::string& worker) {
  if (!enabled_) return shared_;
  const auto it = buses_.find(table_.address_for(worker));
  return it == buses_.end() ? shared_ : *it->second;
}

}  // namespace qdfleet
