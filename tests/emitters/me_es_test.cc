// ME-ES: the explore/exploit alternation and its restarts.
#include <gtest/gtest.h>

#include "master/emitters/me_es.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(MeEs, AlternatesEveryNGenerationsAndRestartsFromTheFittestOrMostNovelElite) {
  Experiment e = make(kMeEs);
  auto& me = dynamic_cast<MeEsEmitter&>(*e.emitter);
  for (uint64_t t = 0; t < 12; ++t) EXPECT_EQ(me.explores(t), (t / 3) % 2 == 1) << t;
  run_local(e, 3);  // exploit 0..2; the switch to explore happens after generation 2
  EXPECT_TRUE(me.member().explore);
  EXPECT_EQ(me.member().es.steps(), 0u);  // fresh optimiser
  // Restarted from an elite of the archive.
  bool from_elite = false;
  for (int c : e.archive->selection_order())
    from_elite |= (e.archive->genotypes().col(c).array() == me.member().es.mean().array()).all();
  EXPECT_TRUE(from_elite);
  run_local(e, 3);  // explore 3..5, then back to exploit from the fittest elite
  EXPECT_FALSE(me.member().explore);
  int best = e.archive->selection_order()[0];
  for (int c : e.archive->selection_order())
    if (e.archive->fitness()[c] > e.archive->fitness()[best]) best = c;
  EXPECT_TRUE((e.archive->genotypes().col(best).array() == me.member().es.mean().array()).all());
}

TEST(MeEs, BadSettingsAreRejectedWithTheirName) {
  EXPECT_NE(config_error_of("me_es { switch_every: 0 }").find("emitter.me_es.switch_every"), std::string::npos);
  EXPECT_NE(config_error_of("me_es { es { population: 3 } }").find("emitter.me_es.es.population"),
            std::string::npos);
}

}  // namespace
}  // namespace qdfleet
