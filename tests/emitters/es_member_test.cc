// What the ES-based emitters share: the batch layout of one ES step, ranks with invalid
// samples, and the checks of the shared settings.
#include <gtest/gtest.h>

#include "common/config_error.h"
#include "master/emitters/es_member.h"
#include "tests/emitters/emitter_fixture.h"

namespace qdfleet {
namespace {

using namespace fixture;

TEST(EsStep, SamplesAreRebuiltExactlyAsTheOptimiserDrawsThem) {
  EsParameters p;
  p.population = 6;
  EsOptimizer es(Eigen::VectorXf::LinSpaced(50, -1, 1), p, 77);
  CandidateBatch b(50);
  EXPECT_EQ(append_es_step(b, es, 3, true), 0);
  ASSERT_EQ(b.size(), 7);
  EXPECT_EQ(b.bases(), 1);
  EXPECT_TRUE((b.genotype(0).array() == es.mean().array()).all());
  for (int i = 0; i < 6; ++i) {
    const Eigen::VectorXf x = b.genotype(1 + i);
    EXPECT_TRUE((x.array() == es.sample(3, i).array()).all()) << i;
  }
  // Mirrored: the pair straddles the mean.
  EXPECT_TRUE(((b.genotype(1) + b.genotype(2)) / 2 - es.mean()).cwiseAbs().maxCoeff() < 1e-6f);
}

TEST(EsStep, InvalidSamplesRankBelowEveryValidOne) {
  const Eigen::VectorXd objective = (Eigen::VectorXd(4) << 5, 100, -3, 1).finished();
  const Eigen::VectorXf r = ranks_valid_first(objective, {1, 0, 1, 1});
  EXPECT_FLOAT_EQ(r[1], -0.5f);  // the invalid 100 ranks last
  EXPECT_FLOAT_EQ(r[0], 0.5f);
  EXPECT_LT(r[2], r[3]);
}

TEST(EsSettings, BadValuesAreRejectedWithTheirName) {
  config::EsParameters es;
  es.set_population(3);
  EXPECT_THROW(validate_es_parameters(es, "x.es"), ConfigError);
  es.set_population(4);
  EXPECT_NO_THROW(validate_es_parameters(es, "x.es"));
  es.set_sigma(0);
  try {
    validate_es_parameters(es, "x.es");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("x.es.sigma"), std::string::npos);
  }
  config::NoveltyConfig n;
  n.set_k(0);
  EXPECT_THROW(validate_novelty(n, "x.novelty"), ConfigError);
}

}  // namespace
}  // namespace qdfleet
