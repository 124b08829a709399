// ES samples travel as (base, scale, noise key): workers must rebuild every candidate bit
// for bit, and the bytes per evaluation must show it.
#include <gtest/gtest.h>

#include <iterator>
#include <string>
#include <vector>

#include "common/wire/work_unit.h"
#include "tests/emitters/emitter_fixture.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

using namespace fixture;

// The fleet against an independent loop: run_local asks, scores each genotype with the
// task's evaluator here and tells, with no scheduler, no work units and no transport. The
// fleet (units of 7 candidates over two worker threads, genotypes rebuilt by the worker
// from bases and noise keys) must give the same archive and the same emitter state, bit
// for bit, for every algorithm and variation operator, over enough generations that ES
// steps, restarts, mode switches and (MEMES-all) offered samples all happen.
TEST(EsOverTheWire, EveryAlgorithmThroughTheFleetEqualsThePlainLoop) {
  const std::string kOperators[] = {"map_elites { batch_size: 32 gaussian { sigma: 0.05 } }",
                                    "map_elites { batch_size: 32 polynomial { } }",
                                    "map_elites { batch_size: 32 sbx { } }"};
  std::vector<std::string> emitters = {kMapElites, kMeSampling, kEs,   kNsEs,  kNsrEs,
                                       kNsraEs,    kMeEs,       kMemes, kMemesAll};
  emitters.insert(emitters.end(), std::begin(kOperators), std::end(kOperators));
  for (const std::string& emitter : emitters) {
    Experiment local = make(emitter, 10, 1500);
    Experiment fleet = make(emitter, 10, 1500);
    run_local(local, 1000);
    ASSERT_GE(local.generation, 15u) << emitter;  // many generations, not one
    fleet.config.mutable_scheduler()->set_unit_size(7);
    const checkpoint::Checkpoint cp = run_in_process(fleet, 2).checkpoint;
    EXPECT_EQ(cp.generation(), local.generation) << emitter;
    EXPECT_EQ(cp.evaluations(), local.evaluations) << emitter;
    EXPECT_EQ(cp.paper_evaluations(), local.paper_evaluations) << emitter;
    expect_same_archive(local.to_checkpoint().archive(), cp.archive());
    EXPECT_EQ(local.emitter->save_state(), cp.emitter_state()) << emitter;
  }
}

TEST(EsOverTheWire, MemesSendsFarFewerBytesThanGenotypes) {
  Experiment e = make("memes { emitters: 4 es { population: 64 } }", 1000, 4 * 65 * 3);
  const RunSummary s = run_in_process(e, 1).summary;
  EXPECT_EQ(s.evaluations, 780u);
  // A genotype alone is 4,000 bytes; a sample is 22 bytes plus its share of the mean.
  EXPECT_LT(s.work_bytes_per_eval, 4000.0 / 10);
  EXPECT_GT(s.work_bytes_per_eval, work_unit::kBytesPerCandidate);
  EXPECT_GT(s.result_bytes_per_eval, 8 + 16);
}

}  // namespace
}  // namespace qdfleet
