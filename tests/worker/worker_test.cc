// A worker's credit reports (work_request_t) count the units of the newest epoch of a run:
// a master resumed from a checkpoint keeps its run id and numbers its units from 1 again,
// and a report of the old epoch's sequence numbers would have it count units in transit
// as received.
#include "worker/worker.h"

#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "common/wire/transport.h"
#include "common/wire/work_unit.h"
#include "proto/config.pb.h"
#include "qdwire/work_request_t.hpp"

namespace qdfleet {
namespace {

constexpr int64_t kRun = 5;

class WorkerReports : public ::testing::Test {
 protected:
  WorkerReports() : bus_(io_, "memq://") {
    config::TaskConfig task;
    task.set_name("arm");
    task.mutable_arm()->set_dof(2);
    task.SerializeToString(&task_);
    WorkerOptions o;
    o.id = "w";
    o.threads = 1;
    o.quiet = true;
    worker_ = std::make_unique<Worker>(io_, bus_, o);
    bus_.subscribe("QD/REQUEST", [this](const std::string&, const uint8_t* d, size_t n) {
      qdwire::work_request_t r;
      if (decode_exact(d, n, r)) last_ = r;
    });
    bus_.start();
    worker_->start();
  }
  ~WorkerReports() override { worker_->stop(); }

  // Sends unit `seq` of `epoch` and lets the worker evaluate it and report.
  void send(int32_t epoch, int64_t seq) {
    WorkUnitWriter writer(kRun, epoch, task_, 2);
    writer.begin(seq, 0, 0, seq);
    const float genotype[2] = {0.1f, 0.2f};
    writer.add(0, genotype, 0, 0, 1);
    bus_.publish_message("QD/WORK/w", writer.unit());
    io_.run_for(std::chrono::milliseconds(200));
  }

  boost::asio::io_context io_;
  LcmBus bus_;
  std::string task_;
  std::unique_ptr<Worker> worker_;
  qdwire::work_request_t last_{};
};

TEST_F(WorkerReports, CountTheUnitsOfTheNewestEpoch) {
  for (int64_t seq = 1; seq <= 3; ++seq) send(0, seq);
  EXPECT_EQ(last_.run_id, kRun);
  EXPECT_EQ(last_.epoch, 0);
  EXPECT_EQ(last_.last_seq_received, 3);
  send(1, 1);  // the resumed master's first unit
  EXPECT_EQ(last_.epoch, 1);
  EXPECT_EQ(last_.last_seq_received, 1);
  send(0, 9);  // a late unit of the old epoch does not count
  EXPECT_EQ(last_.epoch, 1);
  EXPECT_EQ(last_.last_seq_received, 1);
  send(1, 2);
  EXPECT_EQ(last_.last_seq_received, 2);
}

}  // namespace
}  // namespace qdfleet
