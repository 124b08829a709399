// ES samples travel as (base, scale, noise key): workers must rebuild every candidate bit
// for bit, and the bytes per evaluation must show it.
#include <gtest/gtest.h>

#include "common/wire/work_unit.h"
#include "tests/emitters/emitter_fixture.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(EsOverTheWire, WorkersRebuildEverySampleBitForBit) {
  // Same archive whether the samples are rebuilt by workers or scored here: the worker's
  // noise is the master's, bit for bit.
  for (const char* emitter : {kMemes, kNsraEs, kMeSampling}) {
    Experiment local = make(emitter, 10, 1500);
    Experiment fleet = make(emitter, 10, 1500);
    run_local(local, 1000);
    fleet.config.mutable_scheduler()->set_unit_size(7);
    const checkpoint::Checkpoint cp = run_in_process(fleet, 2).checkpoint;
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
