// Policy-gradient children over the fleet (scheduler.policy_gradients_on_workers). For one
// generation's PolicyGradientWork it publishes what the workers need and have not been sent
// (the critics; the replay buffer's observations since the last generation), sends each live
// worker a share of the children in variation units (proto/lcm/variation_unit_t.lcm), and
// meanwhile computes its own share on its own threads. The workers' children it computes
// too once their lease has run out (3 x the time they should take at the master's own pace,
// at least min(1 s, scheduler.lease_floor_s)), or at once when a worker gives up on a unit. The first copy of
// a child to arrive is taken: every copy is the same (common/learning/policy_improvement.h), so
// the archive does not depend on who computed what, on lost messages or on dead workers. A
// stale answer (the worker lacks chunks) makes the master publish those again and resend
// the unit once.
// Everything but the master's own children runs on the io thread.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/wire/transport.h"
#include "master/emitters/policy_gradient.h"
#include "master/run/fleet_job.h"
#include "master/run/fleet_routes.h"
#include "master/run/run_reporter.h"
#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"

namespace qdfleet {

namespace fleet_variation {
// A worker's share of the children: jobs [first, first + count).
struct Unit {
  std::string worker;
  int first = 0, count = 0;
  int sends = 0;
};
}  // namespace fleet_variation

class FleetVariation : public FleetJob<PolicyGradientWork, fleet_variation::Unit> {
 public:
  // task_config: the serialized config::TaskConfig (the workers build the policy network
  // from it); max_bytes: the most bytes a message may take (scheduler.max_unit_bytes);
  // threads: the master's own; lease_floor_s: the scheduler's. The learners go out on `bus`
  // (every worker needs them); a worker's units on its route, naming its reply address.
  FleetVariation(boost::asio::io_context& io, LcmBus& bus, FleetRoutes& routes,
                 const Channels& channels, int64_t run_id, int32_t epoch, std::string task_config, int max_bytes,
                 int threads, double lease_floor_s, RunReporter& reporter);
  ~FleetVariation();  // stop()

  // Computes `work`'s children (generation `generation`) with `workers` (id, threads) and
  // calls `done` on the io thread once all are in `work`.
  void start(std::shared_ptr<PolicyGradientWork> work, uint64_t generation,
             const std::vector<std::pair<std::string, int>>& workers, std::function<void()> done);
  // A message on <prefix>/VARIATION_RESULT (io thread), heard on the master's reply address
  // or not.
  void on_result(const qdwire::variation_result_t& r, size_t size, bool via_reply);
  // Abandons the generation in progress (the run is ending) and joins the master's threads.
  void stop();

  const VariationCounts& counts() const { return counts_; }

 private:
  void publish_learners();
  // Learner `learner`'s critic, and the observations of transitions [first, first + count):
  // the chunks published.
  int publish_critic(int learner);
  int publish_observations(int64_t first, int64_t count);
  void publish(const qdwire::learner_chunk_t& chunk);
  void send(int64_t unit_id);
  // The child of job i, from a worker or from the master's threads.
  void take(int i, const Eigen::VectorXf& child, bool by_worker);
  void repair(const qdwire::variation_result_t& stale);
  void join();
  // The master's threads' loop.
  void compute_locally(uint64_t phase, const std::shared_ptr<const PolicyGradientWork>& work);
  // Ends the wait for the workers' share: the master's threads take it on now.
  void stop_waiting();

  LcmBus& bus_;
  std::string task_config_;
  double lease_floor_s_;

  int workers_share_ = 0;                          // jobs [0, workers_share_) went to workers
  std::atomic<int> next_own_{-1};                  // the next job of the master's own share
  std::atomic<int> next_theirs_{-1};               // the next of the workers' share, after the wait
  std::mutex wait_mutex_;
  std::condition_variable wait_cv_;
  std::chrono::steady_clock::time_point deadline_;  // the workers' lease (under wait_mutex_)
  std::atomic<int64_t> own_ns_{0}, own_children_{0};  // the master's time per child, this generation
  double child_seconds_ = 0;                          // ... and as last measured
  int64_t published_ = -1;                       // observations published up to this transition
  std::set<std::pair<int64_t, int64_t>> repaired_;  // ranges published again this generation
  std::set<int> critics_repaired_;
  VariationCounts counts_;
};

}  // namespace qdfleet
