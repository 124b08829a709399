// What a job the master spreads over the fleet for one generation shares, whatever it
// computes (FleetVariation: policy-gradient children; FleetTraining: PBT agents): the run it
// belongs to, the units sent this generation, the master's own threads working beside the
// workers, the checks every answer goes through, and the end of the generation (its time
// counted, `done` called on the io thread). The work and what a unit carries (a Unit with
// its `worker` at least) are the job's own.
#pragma once

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "master/run/fleet_routes.h"
#include "master/run/run_reporter.h"

namespace qdfleet {

template <class Work, class Unit>
class FleetJob {
 public:
  FleetJob(const FleetJob&) = delete;
  FleetJob& operator=(const FleetJob&) = delete;

  bool running() const { return work_ != nullptr; }

 protected:
  // answer: how messages name an answer of this job ("train result").
  FleetJob(boost::asio::io_context& io, FleetRoutes& routes, const Channels& channels, int64_t run_id,
           int32_t epoch, int max_bytes, int threads, RunReporter& reporter, std::string answer)
      : io_(io),
        routes_(routes),
        channels_(channels),
        run_id_(run_id),
        epoch_(epoch),
        max_bytes_(max_bytes),
        threads_(std::max(1, threads)),
        reporter_(reporter),
        answer_(std::move(answer)) {}
  ~FleetJob() = default;

  // Takes generation `generation`'s work (the previous one stopped) and returns its phase:
  // what the master's threads post back names it, and a post of another phase is dropped.
  uint64_t begin(std::shared_ptr<Work> work, uint64_t generation, std::function<void()> done) {
    work_ = std::move(work);
    generation_ = generation;
    done_ = std::move(done);
    started_ = std::chrono::steady_clock::now();
    units_.clear();
    return ++phase_;
  }
  // A new unit of this generation, and its id.
  int64_t add_unit(Unit unit) {
    const int64_t id = next_unit_id_++;
    units_[id] = std::move(unit);
    return id;
  }
  // The master's threads, each running `body`.
  void start_threads(const std::function<void()>& body) {
    stopping_ = false;
    for (int t = 0; t < threads_; ++t) pool_.emplace_back(body);
  }
  void join_threads() {
    for (std::thread& t : pool_) t.join();
    pool_.clear();
  }
  // The unit an answer names, once it is of this run and epoch, of this generation and from
  // the worker the unit went to; else null (a forged answer counted as rejected; one of an
  // earlier generation, whose work was done before it came, dropped quietly).
  Unit* unit_answered(const std::string& worker_id, int64_t run_id, int32_t epoch, int64_t unit_id) {
    if (run_id != run_id_ || epoch != epoch_) return rejected(" from another run or epoch");
    const auto unit = units_.find(unit_id);
    if (unit == units_.end()) {
      if (unit_id < 1 || unit_id >= next_unit_id_) reporter_.reject(answer_ + " for an unknown unit");
      return nullptr;
    }
    if (worker_id != unit->second.worker) return rejected(" from another worker");
    return &unit->second;
  }
  // Ends the generation (the threads joined): its time into `seconds`, the work and its
  // units forgotten, then `done` (which may begin the next).
  void finish(double& seconds) {
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
    std::function<void()> done = std::move(done_);
    forget();
    done();
  }
  // Forgets the generation's work without ending it (the threads joined): nothing is called.
  void forget() {
    ++phase_;
    work_.reset();
    units_.clear();
    done_ = nullptr;
  }

  boost::asio::io_context& io_;
  FleetRoutes& routes_;
  Channels channels_;
  int64_t run_id_;
  int32_t epoch_;
  int max_bytes_;
  int threads_;
  RunReporter& reporter_;

  std::shared_ptr<Work> work_;
  uint64_t generation_ = 0;
  std::chrono::steady_clock::time_point started_;
  std::map<int64_t, Unit> units_;  // by unit id, this generation's
  int64_t next_unit_id_ = 1;
  std::atomic<uint64_t> phase_{0};  // begin() count, and +1 when a generation ends
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> pool_;

 private:
  Unit* rejected(const char* why) {
    reporter_.reject(answer_ + why);
    return nullptr;
  }

  std::string answer_;
  std::function<void()> done_;
};

}  // namespace qdfleet
