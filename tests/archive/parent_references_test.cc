// MAP-Elites children by reference: a unit names its parents by elite id and carries each
// child as a recipe; a worker holding the parents rebuilds every child bit for bit as the
// master's batch (and the archive, lazily) builds it. Elite ids name one elite each.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <memory>
#include <vector>

#include "common/genotype_digest.h"
#include "common/rng.h"
#include "common/wire/work_unit.h"
#include "master/archive/archive.h"
#include "master/archive/candidate_batch.h"
#include "master/archive/cell_locator.h"
#include "master/emitters/isoline.h"

namespace qdfleet {
namespace {

constexpr int kDim = 7;

// Two parents and three isoline children (one with both parents the same), then an ES
// sample of an anonymous base.
CandidateBatch sample_batch() {
  CandidateBatch b(kDim);
  b.set_bounds(Eigen::VectorXf::Constant(kDim, -0.5f), Eigen::VectorXf::Constant(kDim, 0.5f));
  Rng fill(3);
  Eigen::VectorXf x(kDim);
  for (int p = 0; p < 2; ++p) {
    for (int k = 0; k < kDim; ++k) x[k] = static_cast<float>(fill.uniform()) - 0.5f;
    const int base = b.add_base(x);
    b.set_base_elite(base, 10 + p, genotype_digest(x.data(), kDim));
  }
  Rng rng(derive_key(9, 1), 5);
  const IsolineNoise noise = take_isoline_noise(rng, kDim, 3);
  b.add_isoline_child(0, 1, 0.05f, 0.4f, noise.key, noise.iso_element(0), noise.line_element(0));
  b.add_isoline_child(1, 0, 0.05f, 0.4f, noise.key, noise.iso_element(1), noise.line_element(1));
  b.add_isoline_child(1, 1, 0.0f, 0.4f, noise.key, noise.iso_element(2), noise.line_element(2));
  b.add_genotype(Eigen::VectorXf::Constant(kDim, 0.25f));
  b.add_candidate(2, 0.1f, 77);
  return b;
}

qdwire::eval_batch_t write_unit(const CandidateBatch& c, bool references) {
  WorkUnitWriter w(1, 0, "", kDim);
  w.set_parent_refs(references);
  w.begin(1, 0, 0, 1);
  auto base = [&c](int b) { return WorkUnitWriter::Base{b, c.base(b), c.base_elite(b), c.base_digest(b)}; };
  for (int i = 0; i < c.size(); ++i) {
    if (c.is_isoline(i))
      w.add_isoline(base(c.base_of(i)), base(c.partner_of(i)), c.scale_of(i), c.line_scale_of(i), c.noise_key_of(i),
                    c.iso_element_of(i), c.line_element_of(i), i);
    else
      w.add(c.base_of(i), c.base(c.base_of(i)), c.scale_of(i), c.noise_key_of(i), i);
  }
  return w.unit();
}

TEST(ParentReferences, AWorkerRebuildsEveryChildAsTheMastersBatch) {
  const CandidateBatch c = sample_batch();
  const Eigen::MatrixXf expected = c.genotypes();
  const std::vector<float> lower(kDim, -0.5f), upper(kDim, 0.5f);
  for (const bool references : {true, false}) {
    const qdwire::eval_batch_t u = write_unit(c, references);
    ASSERT_TRUE(well_formed(u));
    EXPECT_EQ(u.n_parent_refs, references ? 2 : 0);
    EXPECT_EQ(u.n_bases, references ? 1 : 3);  // the children's parents, then the explicit base (and sample's)
    EXPECT_EQ(u.n_line, u.count);
    std::vector<const float*> parents;
    if (references) {
      EXPECT_EQ(u.parent_elite, (std::vector<int64_t>{10, 11}));
      parents = {c.base(0), c.base(1)};  // as the worker's cache holds them
    }
    std::vector<float> out(static_cast<size_t>(kDim) * u.count);
    rebuild_genotypes(u, 0, u.count, out.data(), parents, lower.data(), upper.data());
    EXPECT_TRUE((Eigen::Map<const Eigen::MatrixXf>(out.data(), kDim, u.count).array() == expected.array()).all())
        << (references ? "by reference" : "inline");
  }
  // With references the parents cost their references, not their genotypes.
  EXPECT_EQ(write_unit(c, false).getEncodedSize() - write_unit(c, true).getEncodedSize(),
            2 * work_unit::base_bytes(kDim) - 2 * work_unit::kBytesPerParentRef);
}

// The null workers' recipe mode (qd-worker --null-recipes) answers from a candidate's recipe:
// the same identity whether its parents travel whole or by reference, another for every
// other candidate, and another when any part of the recipe changes.
TEST(ParentReferences, ACandidatesRecipeIdentityIsTheSameWholeOrByReference) {
  const CandidateBatch c = sample_batch();
  const qdwire::eval_batch_t whole = write_unit(c, false), referenced = write_unit(c, true);
  const std::vector<uint64_t> whole_digests = base_digests(whole), referenced_digests = base_digests(referenced);
  std::vector<uint64_t> seen;
  for (int i = 0; i < c.size(); ++i) {
    const uint64_t id = recipe_identity(whole, whole_digests, i);
    EXPECT_EQ(id, recipe_identity(referenced, referenced_digests, i)) << i;
    EXPECT_EQ(std::count(seen.begin(), seen.end(), id), 0) << i;
    seen.push_back(id);
  }
  for (int part = 0; part < 5; ++part) {
    qdwire::eval_batch_t changed = referenced;
    if (part == 0) changed.episode_seeds[0] += 1;
    if (part == 1) changed.noise_key[0] += 1;
    if (part == 2) changed.iso_element[0] += 1;
    if (part == 3) changed.line_scale[0] *= 2;
    if (part == 4) changed.parent_digest[1] += 1;  // the partner's
    EXPECT_NE(recipe_identity(changed, base_digests(changed), 0), seen[0]) << part;
  }
}

TEST(ParentReferences, SlicesAndRepeatsKeepTheRecipes) {
  const CandidateBatch c = sample_batch();
  const CandidateBatch tail = c.slice(1, 3);
  ASSERT_EQ(tail.size(), 3);
  EXPECT_TRUE(tail.is_isoline(0) && tail.is_isoline(1) && !tail.is_isoline(2));
  EXPECT_EQ(tail.base_elite(tail.base_of(0)), 11);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE((tail.genotype(i).array() == c.genotype(1 + i).array()).all()) << i;
  const CandidateBatch twice = c.repeated(2);
  ASSERT_EQ(twice.size(), 2 * c.size());
  for (int i = 0; i < twice.size(); ++i)
    EXPECT_TRUE((twice.genotype(i).array() == c.genotype(i / 2).array()).all()) << i;
  CandidateBatch cut = c;
  cut.truncate(2);
  EXPECT_EQ(cut.size(), 2);
  EXPECT_TRUE((cut.genotype(1).array() == c.genotype(1).array()).all());
}

TEST(ParentReferences, UnitsCountAReferencedParentAsItsReference) {
  const CandidateBatch c = sample_batch();
  // 300 bytes of overhead, 30 a candidate, 22 more a child, whole bases 4 * kDim, references 16.
  const UnitCost by_reference{300, 30, 4 * kDim, 32767, 22, 16};
  const UnitCost inline_bases{300, 30, 4 * kDim, 32767, 22, 0};
  // Children 0-2 and the two samples: parents 2 x 16, then bases 2 x 28.
  const int first_three = 300 + 3 * 52 + 32;
  EXPECT_EQ(split_into_units(c, 100, first_three, by_reference).size(), 2u);
  EXPECT_EQ(split_into_units(c, 100, first_three + 2 * 30 + 2 * 28, by_reference).size(), 1u);
  EXPECT_EQ(split_into_units(c, 100, first_three, by_reference)[0].count, 3);
  EXPECT_EQ(split_into_units(c, 100, first_three, inline_bases)[0].count, 2);  // 28-byte parents: less fits
}

TEST(ParentReferences, MalformedRecipesAreRefused) {
  const CandidateBatch c = sample_batch();
  qdwire::eval_batch_t u = write_unit(c, true);
  ASSERT_TRUE(well_formed(u));
  qdwire::eval_batch_t bad = u;
  bad.partner_index[0] = static_cast<int16_t>(u.n_bases + u.n_parent_refs);  // past the last base
  EXPECT_FALSE(well_formed(bad));
  bad = u;
  bad.partner_index[0] = -2;
  EXPECT_FALSE(well_formed(bad));
  bad = u;
  bad.line_scale[1] = NAN;
  EXPECT_FALSE(well_formed(bad));
  bad = u;
  bad.parent_elite[0] = 0;
  EXPECT_FALSE(well_formed(bad));
  bad = u;
  bad.n_line = 1;
  bad.partner_index.resize(1);
  bad.line_scale.resize(1);
  bad.iso_element.resize(1);
  bad.line_element.resize(1);
  EXPECT_FALSE(well_formed(bad));
  bad = u;
  bad.base_index[4] = static_cast<int16_t>(u.n_bases + u.n_parent_refs);
  EXPECT_FALSE(well_formed(bad));
  EXPECT_TRUE(has_isoline_children(u));
}

TEST(ParentReferences, EveryEliteHasAnIdOfItsOwnAndTheArchiveBuildsOnlyWinners) {
  auto locator = std::make_shared<GridLocator>(std::vector<uint32_t>{4}, Eigen::VectorXd::Zero(1), Eigen::VectorXd::Ones(1));
  Archive archive(locator, kDim);
  const CandidateBatch c = sample_batch();
  EvaluatedBatch offers;
  offers.fitness = Eigen::VectorXd::LinSpaced(c.size(), 1, c.size());
  offers.descriptors = Eigen::MatrixXd::Constant(1, c.size(), 0.1);
  offers.descriptors(0, 4) = 0.9;
  offers.valid.assign(c.size(), 1);
  std::vector<int> built;
  offers.genotype_of = [&](int i, float* out) {
    built.push_back(i);
    c.write_genotype(i, out);
  };
  archive.add(offers);
  // Cell 0's winner is candidate 3 (the best of 0-3), cell 3's candidate 4.
  EXPECT_EQ(built, (std::vector<int>{3, 4}));
  const int cell0 = locator->locate(offers.descriptors.col(0).data());
  const int cell3 = locator->locate(offers.descriptors.col(4).data());
  EXPECT_TRUE((archive.genotypes().col(cell0).array() == c.genotype(3).array()).all());
  const int64_t id0 = archive.elite_id(cell0), id3 = archive.elite_id(cell3);
  EXPECT_GT(id0, 0);
  EXPECT_NE(id0, id3);
  EXPECT_EQ(archive.elite_digest(cell0), genotype_digest(archive.genotypes().col(cell0).data(), kDim));
  EXPECT_EQ(archive.elite_id(locator->locate(std::vector<double>{0.5}.data())), 0);  // empty
  // A better elite in cell 0 is another elite.
  offers.fitness.setConstant(100);
  offers.valid.assign(c.size(), 0);
  offers.valid[1] = 1;
  archive.add(offers);
  EXPECT_NE(archive.elite_id(cell0), id0);
  EXPECT_GT(archive.elite_id(cell0), id3);
  EXPECT_EQ(archive.elite_id(cell3), id3);
}

}  // namespace
}  // namespace qdfleet
