// PBT agents trained over the fleet (scheduler.agents_on_workers). For one generation's
// TrainingWork it sends a share of the agents to the live workers as train units
// (proto/lcm/train_unit_t.lcm), each with the strings its worker is not known to hold: the
// agent's learner, and its buffer whole or, when the worker holds the buffer the agent had
// at its last training, only the transitions added since (the worker keeps what it trained;
// worker/agent_host.h). Meanwhile the master's threads train the rest in place, and then,
// rather than wait, the workers' agents on copies, those a worker would reach last first
// (backup tasks: a lost message or a dead worker costs no lease). A worker that lacks a
// string gets the agent whole once more. The first trained learner of an agent is taken,
// and a copy still training stops within TrainingWork::kStepsPerCheck steps: every copy is
// the same, so the agents and the archive do not depend on who trained what, on lost
// messages or on dead workers. The master keeps every agent whole throughout, so a dead
// worker loses nothing.
// Everything but the master's own training runs on the io thread.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/wire/transport.h"
#include "common/learning/training_work.h"
#include "master/run/fleet_job.h"
#include "master/run/fleet_routes.h"
#include "master/run/run_reporter.h"
#include "qdwire/train_result_t.hpp"

namespace qdfleet {

namespace fleet_training {
// A trained learner's pieces, by the digest they name (a forged piece names another).
struct Assembly {
  std::string bytes;
  std::set<int64_t> offsets;
  int64_t received = 0;
};
// One agent sent to a worker.
struct Unit {
  std::string worker;
  int job = 0;
  int sends = 0;
  int64_t learner_size = 0;  // the trained learner has the untrained one's size
  std::map<std::string, Assembly> learners;
};
}  // namespace fleet_training

class FleetTraining : public FleetJob<TrainingWork, fleet_training::Unit> {
 public:
  // max_bytes: the most bytes a message may take (scheduler.max_unit_bytes); threads: the
  // master's own.
  FleetTraining(boost::asio::io_context& io, FleetRoutes& routes, const Channels& channels, int64_t run_id,
                int32_t epoch, int max_bytes, int threads, RunReporter& reporter);
  ~FleetTraining();  // stop()

  // Trains `work`'s agents (generation `generation`) with `workers` (id, threads) and calls
  // `done` on the io thread once every agent is trained (TrainingWork::apply() done).
  void start(std::shared_ptr<TrainingWork> work, uint64_t generation,
             const std::vector<std::pair<std::string, int>>& workers, std::function<void()> done);
  // A message on <prefix>/TRAIN_RESULT (io thread), heard on the master's reply address or not.
  void on_result(const qdwire::train_result_t& r, size_t size, bool via_reply);
  // Ends the generation here and now: the master's threads train what is not back, then
  // `done` runs (before this returns). For a run that stops mid-training.
  void complete_now();
  // Abandons the generation in progress and joins the master's threads (each ends the agent
  // it is training).
  void stop();

  const TrainingCounts& counts() const { return counts_; }

 private:
  // A buffer as a worker knows it: its name and the transitions it had.
  struct BufferName {
    std::string name;
    int64_t added = -1;
  };
  // A worker's share of the jobs: job `job` to `worker`, which should reach it after
  // `reached` rounds of its threads.
  struct Assignment {
    int job = 0;
    std::string worker;
    int reached = 0;
  };
  // The jobs the live workers get (by before_ and held_), in backup order.
  std::vector<Assignment> assign_jobs(const std::vector<std::pair<std::string, int>>& workers);
  // Sends job's agent to `worker` as unit `unit_id`; `whole`: learner and buffer whole,
  // whatever the worker is believed to hold.
  void send(int64_t unit_id, bool whole);
  void send_string(const std::string& worker, int8_t kind, const std::string& digest, const std::string& bytes);
  // Messages go out in bursts of at most kBurstBytes (fleet_training.cc), in order.
  void queue(size_t bytes, std::function<void()> publish);
  void drain();
  void take_piece(fleet_training::Unit& u, const qdwire::train_result_t& r);
  // Whether every job is done: then applies, and calls done (io thread).
  void check_complete();
  void compute_locally(uint64_t phase, const std::shared_ptr<TrainingWork>& work);

  std::vector<BufferName> before_;   // by agent: the name its buffer had, held by some worker
  std::vector<BufferName> after_;    // by agent: the name of its buffer as trained (for the next generation)
  std::map<std::string, std::set<std::string>> held_;  // names each worker is believed to hold
  std::vector<int> own_jobs_, backup_jobs_;  // the master's own, and the workers' in backup order
  std::atomic<int> next_own_{-1}, next_backup_{-1};  // the next of each, from the back
  std::atomic<uint64_t> taken_over_{0}, by_master_{0};
  struct Outgoing {
    size_t bytes = 0;
    std::function<void()> publish;
  };
  std::deque<Outgoing> outbox_;
  boost::asio::steady_timer pace_timer_;
  bool pacing_ = false;  // the timer is set for the rest of outbox_
  TrainingCounts counts_;
};

}  // namespace qdfleet
