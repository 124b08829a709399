// Where the master sends each worker's units: the worker's own address when it announced
// one and units sent there arrive, else the shared group (common/wire/own_address.h). And
// where the worker answers: units name the master's own address (its "reply address") and
// the worker sends its results and requests there from a socket that joins no group
// (common/wire/udpm_sender.h), so no other worker's link receives them. Heartbeats stay on
// the shared group: they carry the worker's credit too, so a broken reply path slows the
// fleet until the fallback below, and never stops it.
//
// A route is confirmed by the worker's credit reports (last_seq_received reaching a unit sent
// on its own address). A worker that reports kConfirmSeconds after the first such unit that
// it has not received it is sent its units on the shared group from then on (a firewall or
// a switch that passes the shared group only): the run slows, nothing is lost.
//
// Answers are confirmed by the first one heard on the reply address. A worker whose
// heartbeats report kMinUnheardReplies answers sent there since the master first heard it,
// none of them heard, for kConfirmSeconds, is asked to answer on the shared group from then
// on (a firewall that drops the master's address).
//
// RouteTable is the decision, FleetRoutes the buses it needs. Io thread only.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "common/wire/transport.h"

namespace qdfleet {

class RouteTable {
 public:
  static constexpr double kConfirmSeconds = 3.0;
  // Routes of workers not heard for this long may be forgotten (forget_silent).
  static constexpr double kForgetSeconds = 60.0;
  static constexpr int64_t kMinUnheardReplies = 4;

  explicit RouteTable(int64_t run_id) : run_id_(run_id) {}

  // A worker's heartbeat or request: the address it announced (validated; "" for none) and
  // its credit report. Returns true when this report moved it to the shared group.
  bool heard(const std::string& worker, const std::string& address, int64_t run_id, int64_t last_seq, double now);
  // Where the worker's units go ("" for the shared group), and the record that work unit
  // `seq` went out there.
  const std::string& address_for(const std::string& worker) const;
  void sent(const std::string& worker, int64_t seq, double now);
  // The worker's units go on the shared group from now on, with no warning (no bus for it).
  void use_shared(const std::string& worker);
  // Drops the routes of workers silent for kForgetSeconds; whether `address` is still routed to.
  void forget_silent(double now);
  bool routes_to(const std::string& address) const;

  // A heartbeat's count of the answers the worker sent to reply addresses. Returns true
  // when this report moved its answers to the shared group.
  bool heard_replies(const std::string& worker, int64_t replies_sent, double now);
  // An answer of the worker's arrived on the reply address.
  void heard_reply(const std::string& worker);
  // Whether the worker's units name the reply address.
  bool replies_to_master(const std::string& worker) const;

 private:
  struct Route {
    std::string address;     // announced
    bool shared = false;     // moved to the shared group
    int64_t first_seq = 0;   // the first unit sent on the address (0: none yet)
    double first_sent = 0;
    bool confirmed = false;
    double last_heard = 0;
    int64_t replies_baseline = -1;  // replies_sent when first heard
    double replies_unheard_since = -1;
    bool reply_heard = false;
    bool replies_shared = false;
  };
  int64_t run_id_;
  std::map<std::string, Route> routes_;  // by worker
};

class FleetRoutes {
 public:
  // Send-only buses open for workers' addresses at most (a socket each): at the limit the
  // routes of silent workers are forgotten, and if that frees none, a new worker's units
  // go on the shared group.
  static constexpr size_t kMaxBuses = 512;

  // Own addresses only when `enabled` and `shared` is a udpm bus.
  FleetRoutes(LcmBus& shared, int64_t run_id, bool enabled);

  // RouteTable::heard, opening the bus a new address needs.
  bool heard(const std::string& worker, const std::string& address, int64_t run_id, int64_t last_seq, double now);
  // The bus for the worker's units, and the record that work unit `seq` went out on it.
  LcmBus& bus_for(const std::string& worker);
  void sent(const std::string& worker, int64_t seq, double now) { table_.sent(worker, seq, now); }

  // Units name `address` for their answers from now on: the master hears it ("" for none).
  void set_reply_address(std::string address) { reply_address_ = enabled_ ? std::move(address) : ""; }
  // The reply address a unit for the worker names ("": answer on the shared group).
  const std::string& reply_address_for(const std::string& worker) const;
  bool heard_replies(const std::string& worker, int64_t replies_sent, double now) {
    return !reply_address_.empty() && table_.heard_replies(worker, replies_sent, now);
  }
  void heard_reply(const std::string& worker) { table_.heard_reply(worker); }

 private:
  LcmBus& shared_;
  bool enabled_;
  RouteTable table_;
  std::map<std::string, std::unique_ptr<LcmBus>> buses_;  // send-only, by address
  std::string reply_address_;
};

}  // namespace qdfleet
