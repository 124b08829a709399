// Random search: its candidates, its settings' check, and its resumption.
#include <gtest/gtest.h>

#include "master/emitters/random_search.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(RandomSearch, AsksForBatchSizeGenotypesInsideTheInitialisationBox) {
  Experiment e = make("random_search { batch_size: 40 }");
  ASSERT_NE(dynamic_cast<RandomSearchEmitter*>(e.emitter.get()), nullptr);
  const Eigen::MatrixXf g = e.emitter->ask(0, *e.archive).genotypes();
  ASSERT_EQ(g.cols(), 40);
  EXPECT_GE(g.minCoeff(), 0.0f);  // the arm's box is [0, 1]^dof
  EXPECT_LE(g.maxCoeff(), 1.0f);
  EXPECT_NE(g, e.emitter->ask(1, *e.archive).genotypes()) << "each generation draws anew";
  run_local(e, 3);
  EXPECT_GT(e.archive->filled(), 0);
  EXPECT_EQ(e.evaluations, 120u);
}

TEST(RandomSearch, ABatchSizeOfZeroIsRefusedByName) {
  EXPECT_NE(config_error_of("random_search { batch_size: 0 }").find("emitter.random_search.batch_size"),
            std::string::npos);
}

TEST(RandomSearch, ResumesExactlyFromACheckpoint) {
  expect_resumes_exactly("random_search", "random_search { batch_size: 32 }");
}

}  // namespace
}  // namespace qdfleet
