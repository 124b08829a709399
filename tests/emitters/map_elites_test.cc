// MAP-Elites: random genotypes while the archive is empty, isoline children of elites
// afterwards, and the checks of its settings.
#include <gtest/gtest.h>

#include "master/emitters/map_elites.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(MapElites, StartsWithTheInitialPopulationInsideTheBoundsThenBatchSizeChildren) {
  Experiment e = make("map_elites { batch_size: 32 initial_population: 50 }");
  const CandidateBatch first = e.emitter->ask(0, *e.archive);
  ASSERT_EQ(first.size(), 50);
  const Eigen::MatrixXf g = first.genotypes();
  EXPECT_GE(g.minCoeff(), 0.0f);
  EXPECT_LE(g.maxCoeff(), 1.0f);
  run_local(e, 1);
  EXPECT_GT(e.archive->filled(), 0);
  EXPECT_EQ(e.emitter->ask(1, *e.archive).size(), 32);
}

TEST(MapElites, BadSettingsAreRejectedWithTheirName) {
  EXPECT_NE(config_error_of("map_elites { batch_size: 0 }").find("emitter.map_elites.batch_size"),
            std::string::npos);
  EXPECT_NE(config_error_of("map_elites { isoline { iso_sigma: -1 } }").find("emitter.map_elites.isoline.iso_sigma"),
            std::string::npos);
}

TEST(MapElites, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("map_elites", kMapElites);
}

}  // namespace
}  // namespace qdfleet
