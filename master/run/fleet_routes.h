// Where the master sends each worker's units: the worker's own address when it announced
// one and units sent there arrive, else the shared group (common/wire/own_address.h).
// Results stay on the shared group: LCM's send socket joins the group it sends to, so a
// result address of the master's would reach every worker's link all the same.
//
// A route is confirmed by the worker's credit reports (last_seq_received reaching a unit sent
// on its own address). A worker that reports kConfirmSeconds after the first such unit that
// it has not received it is sent its units on the shared group from then on (a firewall or
// a switch that passes the shared group only): the run slows, nothing is lost.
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

 private:
  struct Route {
    std::string address;     // announced
    bool shared = false;     // moved to the shared group
    int64_t first_seq = 0;   // the first unit sent on the address (0: none yet)
    double first_sent = 0;
    bool confirmed = false;
    double last_heard = 0;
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

 private:
  LcmBus& shared_;
  bool enabled_;
  RouteTable table_;
  std::map<std::string, std::unique_ptr<LcmBus>> buses_;  // send-only, by address
};

}  // namespace qdfleet
