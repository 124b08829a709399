// A worker's credit reports (work_request_t) count the units of the newest epoch of a run:
// a master resumed from a checkpoint keeps its run id and numbers its units from 1 again,
// and a report of the old epoch's sequence numbers would have it count units in transit
// as received. A unit that names parents the worker lacks waits for them and asks for them.
#include "worker/worker.h"

#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "common/wire/transport.h"
#include "common/wire/work_unit.h"
#include "proto/config.pb.h"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "common/genotype_digest.h"
#include "common/tasks/task_spec.h"
#include "master/archive/candidate_batch.h"
#include "worker/evaluators/evaluator_registry.h"

#include <cmath>
#include <map>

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
      if (r.n_missing > 0) asked_ = r.missing_parents;
    });
    bus_.subscribe("QD/RESULT", [this](const std::string&, const uint8_t* d, size_t n) {
      qdwire::eval_result_t r;
      if (decode_exact(d, n, r)) results_[r.unit_id] = r;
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
  std::vector<int64_t> asked_;
  std::map<int64_t, qdwire::eval_result_t> results_;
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

TEST_F(WorkerReports, AsksForTheParentsItLacksAndEvaluatesTheChildOnceTheyCome) {
  send(0, 1);  // the worker serves run kRun, epoch 0
  config::TaskConfig task;
  task.ParseFromString(task_);
  const TaskSpec spec = make_task_spec(task);
  const std::vector<float> parent{0.3f, -0.2f}, partner{-0.1f, 0.4f};
  CandidateBatch batch(2);
  batch.set_bounds(spec.genotype_lower, spec.genotype_upper);
  batch.add_base(Eigen::Map<const Eigen::VectorXf>(parent.data(), 2));
  batch.add_base(Eigen::Map<const Eigen::VectorXf>(partner.data(), 2));
  batch.set_base_elite(0, 5, genotype_digest(parent.data(), 2));
  batch.set_base_elite(1, 6, genotype_digest(partner.data(), 2));
  batch.add_isoline_child(0, 1, 0.05f, 0.3f, 123, 4, 9);
  auto unit = [&](int64_t seq, bool references) {
    WorkUnitWriter writer(kRun, 0, task_, 2);
    writer.set_parent_refs(references);
    writer.begin(seq, 0, 0, seq);
    auto base = [&](int b) { return WorkUnitWriter::Base{b, batch.base(b), batch.base_elite(b), batch.base_digest(b)}; };
    writer.add_isoline(base(0), base(1), 0.05f, 0.3f, 123, 4, 9, 1);
    return writer.unit();
  };
  bus_.publish_message("QD/WORK/w", unit(2, true));
  io_.run_for(std::chrono::milliseconds(300));
  EXPECT_EQ(results_.count(2), 0u) << "evaluated without its parents";
  EXPECT_EQ(asked_, (std::vector<int64_t>{5, 6}));
  qdwire::parent_genotypes_t p{};
  p.run_id = kRun;
  p.epoch = 0;
  p.genotype_dim = 2;
  p.count = 2;
  p.elite = {5, 6};
  p.values = {parent[0], parent[1], partner[0], partner[1]};
  p.n_values = 4;
  bus_.publish_message("QD/PARENTS", p);
  io_.run_for(std::chrono::milliseconds(300));
  ASSERT_EQ(results_.count(2), 1u);
  bus_.publish_message("QD/WORK/w", unit(3, false));  // the same child with its parents inline
  io_.run_for(std::chrono::milliseconds(300));
  ASSERT_EQ(results_.count(3), 1u);
  EXPECT_EQ(results_[2].status, qdwire::eval_result_t::STATUS_OK);
  EXPECT_EQ(results_[2].fitness, results_[3].fitness);
  EXPECT_EQ(results_[2].descriptors, results_[3].descriptors);
  // The child is the master's: its evaluation is that of batch.genotype(0).
  std::unique_ptr<Evaluator> evaluator = make_evaluator(task);
  const Eigen::VectorXf child = batch.genotype(0);
  double fitness = 0, descriptors[2];
  uint8_t valid = 0;
  const int64_t seed = 1;
  evaluator->evaluate(child.data(), 1, &seed, &fitness, descriptors, &valid, nullptr);
  EXPECT_EQ(results_[2].fitness[0], fitness);
}

TEST_F(WorkerReports, IgnoresParentsOfAnotherRun) {
  send(0, 1);
  qdwire::parent_genotypes_t p{};
  p.run_id = kRun + 1;
  p.epoch = 0;
  p.genotype_dim = 2;
  p.count = 1;
  p.elite = {5};
  p.values = {0.1f, 0.2f};
  p.n_values = 2;
  bus_.publish_message("QD/PARENTS", p);
  p.run_id = kRun;
  p.values = {NAN, 0.2f};  // malformed: refused and counted
  bus_.publish_message("QD/PARENTS", p);
  io_.run_for(std::chrono::milliseconds(100));
  EXPECT_EQ(worker_->parent_cache().bytes(), 0u);
  EXPECT_EQ(worker_->parents_rejected(), 1);
}

// With many workers a worker's first unit may come generations into the run: it must hold
// the parents announced before, so it keeps the announcements of the run the master's STATUS
// names (or, before it has heard of any run, of the first it hears of), not another run's.
TEST_F(WorkerReports, KeepsTheParentsOfItsMastersRunBeforeItsFirstUnit) {
  auto parents = [&](int64_t run, int64_t elite, std::vector<float> values) {
    qdwire::parent_genotypes_t p{};
    p.run_id = run;
    p.epoch = 0;
    p.genotype_dim = 2;
    p.count = 1;
    p.elite = {elite};
    p.values = values;
    p.n_values = 2;
    bus_.publish_message("QD/PARENTS", p);
    io_.run_for(std::chrono::milliseconds(50));
  };
  parents(kRun + 1, 3, {0.2f, 0.1f});  // no run known yet: the first one heard of
  EXPECT_GT(worker_->parent_cache().bytes(), 0u);
  qdwire::master_status_t status{};
  status.run_id = kRun;
  status.epoch = 0;
  status.state = qdwire::master_status_t::STATE_RUNNING;
  bus_.publish_message("QD/STATUS", status);
  io_.run_for(std::chrono::milliseconds(50));
  const std::vector<float> parent{0.3f, -0.2f}, partner{-0.1f, 0.4f};
  parents(kRun, 5, parent);
  parents(kRun, 6, partner);
  parents(kRun + 1, 4, {0.5f, 0.5f});  // another run's: ignored
  EXPECT_EQ(worker_->parent_cache().bytes(), 4 * sizeof(float));
  WorkUnitWriter writer(kRun, 0, task_, 2);
  writer.set_parent_refs(true);
  writer.begin(1, 0, 0, 1);
  writer.add_isoline(WorkUnitWriter::Base{0, parent.data(), 5, genotype_digest(parent.data(), 2)},
                     WorkUnitWriter::Base{1, partner.data(), 6, genotype_digest(partner.data(), 2)}, 0.05f, 0.3f,
                     123, 4, 9, 1);
  bus_.publish_message("QD/WORK/w", writer.unit());
  io_.run_for(std::chrono::milliseconds(300));
  ASSERT_EQ(results_.count(1), 1u);
  EXPECT_EQ(results_[1].status, qdwire::eval_result_t::STATUS_OK);
  EXPECT_TRUE(asked_.empty()) << "asked for a parent announced before its first unit";
  EXPECT_EQ(worker_->parent_requests(), 0);
}

}  // namespace
}  // namespace qdfleet
