// A worker's parent cache: it gives a unit's parents only when it holds every one of them
// with the digest the unit names, keeps one run and epoch, and stays within its memory.
#include "worker/parent_cache.h"

#include <gtest/gtest.h>

#include <vector>

#include "common/variation/es_noise.h"
#include "common/genotype_digest.h"

namespace qdfleet {
namespace {

int64_t digest(const std::vector<float>& x) { return static_cast<int64_t>(genotype_digest(x.data(), x.size())); }

const std::vector<float> kLower(3, -0.35f), kUpper(3, 0.35f);

// The recipe of the isoline child of x1 (elite p1) and x2 (elite p2) at noise key `key`,
// with the child it makes in `child`.
ParentRecipe recipe(int64_t p1, int64_t p2, const std::vector<float>& x1, const std::vector<float>& x2,
                    std::vector<float>& child, uint64_t key) {
  child.resize(3);
  isoline_child(x1.data(), x2.data(), 3, key, 5, 0.05f, 17, 0.3f, kLower.data(), kUpper.data(), child.data());
  ParentRecipe r;
  r.parent1 = p1;
  r.parent2 = p2;
  r.iso_sigma = 0.05f;
  r.line_sigma = 0.3f;
  r.key = key;
  r.iso_element = 5;
  r.line_element = 17;
  r.digest = genotype_digest(child.data(), 3);
  return r;
}

TEST(ParentCache, GivesTheParentsOnlyWhenItHoldsThemAll) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{1, 2, 3}, b{4, 5, 6};
  cache.add(7, 0, 1, a.data(), 3);
  std::vector<int64_t> missing;
  const auto found = cache.find(7, 0, {1}, {digest(a)}, 3, nullptr, nullptr, missing);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(*found[0], a);
  EXPECT_TRUE(cache.find(7, 0, {1, 2}, {digest(a), digest(b)}, 3, nullptr, nullptr, missing).empty());
  EXPECT_EQ(missing, (std::vector<int64_t>{2}));
  cache.add(7, 0, 2, b.data(), 3);
  EXPECT_EQ(cache.find(7, 0, {1, 2}, {digest(a), digest(b)}, 3, nullptr, nullptr, missing).size(), 2u);
  EXPECT_TRUE(missing.empty());
}

TEST(ParentCache, AnEntryWithAnotherDigestOrSizeCountsAsMissing) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{1, 2, 3}, forged{1, 2, 3.5f};
  cache.add(7, 0, 1, forged.data(), 3);  // a forged announcement for elite 1
  std::vector<int64_t> missing;
  EXPECT_TRUE(cache.find(7, 0, {1}, {digest(a)}, 3, nullptr, nullptr, missing).empty());
  EXPECT_EQ(missing, (std::vector<int64_t>{1}));
  EXPECT_EQ(cache.digest_mismatches(), 1u);
  EXPECT_TRUE(cache.find(7, 0, {1}, {digest(forged)}, 4, nullptr, nullptr, missing).empty());  // another genotype size
  cache.add(7, 0, 1, a.data(), 3);  // the master's, again: it replaces the forgery
  EXPECT_EQ(cache.find(7, 0, {1}, {digest(a)}, 3, nullptr, nullptr, missing).size(), 1u);
}

// "Unknown" answers a unit that asked: it is late. A unit that arrives after the answer may
// name the elite again (chosen as a parent anew), and asks again.
TEST(ParentCache, AnUnknownAnswerMakesLateOnlyTheUnitsThatAskedBeforeIt) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{1, 2, 3};
  cache.add(7, 0, 1, a.data(), 3);
  const uint64_t asked = cache.unknown_marks();
  EXPECT_FALSE(cache.any_unknown(7, 0, {5}, asked));
  cache.mark_unknown(7, 0, {5});
  EXPECT_TRUE(cache.any_unknown(7, 0, {4, 5}, asked));
  EXPECT_FALSE(cache.any_unknown(7, 0, {4}, asked));
  const uint64_t later = cache.unknown_marks();
  EXPECT_GT(later, asked);
  EXPECT_FALSE(cache.any_unknown(7, 0, {5}, later));
  cache.mark_unknown(7, 0, {5});  // said again to the later unit's request
  EXPECT_TRUE(cache.any_unknown(7, 0, {5}, later));
  EXPECT_FALSE(cache.any_unknown(8, 0, {5}, asked));  // another run
}

TEST(ParentCache, HoldsOneRunAndEpoch) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{1, 2};
  std::vector<int64_t> missing;
  cache.add(7, 1, 1, a.data(), 2);
  EXPECT_TRUE(cache.find(7, 0, {1}, {digest(a)}, 2, nullptr, nullptr, missing).empty());  // a unit of the old epoch
  cache.add(7, 0, 2, a.data(), 2);                                       // late: ignored
  EXPECT_TRUE(cache.find(7, 0, {2}, {digest(a)}, 2, nullptr, nullptr, missing).empty());
  EXPECT_EQ(cache.find(7, 1, {1}, {digest(a)}, 2, nullptr, nullptr, missing).size(), 1u);
  cache.add(8, 0, 3, a.data(), 2);  // another run replaces everything
  EXPECT_TRUE(cache.find(7, 1, {1}, {digest(a)}, 2, nullptr, nullptr, missing).empty());
  EXPECT_EQ(cache.find(8, 0, {3}, {digest(a)}, 2, nullptr, nullptr, missing).size(), 1u);
}

TEST(ParentCache, StaysWithinItsMemoryDroppingTheOldestFirst) {
  const size_t dim = 256;  // 1 KiB a parent
  ParentCache cache(10 * 1024);
  std::vector<float> x(dim);
  for (int64_t e = 1; e <= 25; ++e) {
    x[0] = static_cast<float>(e);
    cache.add(7, 0, e, x.data(), dim);
    EXPECT_LE(cache.bytes(), 10u * 1024) << e;
  }
  EXPECT_EQ(cache.evicted(), 15u);
  std::vector<int64_t> missing;
  x[0] = 25;
  EXPECT_EQ(cache.find(7, 0, {25}, {digest(x)}, dim, nullptr, nullptr, missing).size(), 1u);
  x[0] = 15;
  EXPECT_TRUE(cache.find(7, 0, {15}, {digest(x)}, dim, nullptr, nullptr, missing).empty());
  // A parent larger than the whole cache is never held.
  std::vector<float> huge(4096);
  cache.add(7, 0, 99, huge.data(), huge.size());
  EXPECT_TRUE(cache.find(7, 0, {99}, {digest(huge)}, huge.size(), nullptr, nullptr, missing).empty());
}

TEST(ParentCache, RebuildsEliteFromTheirRecipesWhenAUnitNeedsThem) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{0.1f, 0.2f, 0.3f}, b{-0.3f, 0.0f, 0.4f}, &lower = kLower, &upper = kUpper;
  cache.add(7, 0, 1, a.data(), 3);
  cache.add(7, 0, 2, b.data(), 3);
  std::vector<float> c3, c4;
  ASSERT_TRUE(cache.add_recipe(7, 0, 3, recipe(1, 2, a, b, c3, 11)));
  ASSERT_TRUE(cache.add_recipe(7, 0, 4, recipe(3, 1, c3, a, c4, 12)));  // a child of a recipe
  std::vector<int64_t> missing;
  EXPECT_TRUE(cache.find(7, 0, {4}, {digest(c4)}, 3, nullptr, nullptr, missing).empty()) << "no bounds, no rebuild";
  const auto found = cache.find(7, 0, {4}, {digest(c4)}, 3, lower.data(), upper.data(), missing);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(*found[0], c4);
  EXPECT_EQ(cache.rebuilt(), 2u);  // elite 3 on the way
  // A forged recipe (its digest is not what it makes) is dropped, never used.
  ParentRecipe forged = recipe(1, 2, a, b, c3, 99);
  forged.key = 98;
  ASSERT_TRUE(cache.add_recipe(7, 0, 5, forged));
  EXPECT_TRUE(cache.find(7, 0, {5}, {static_cast<int64_t>(forged.digest)}, 3, lower.data(), upper.data(), missing).empty());
  EXPECT_EQ(missing, (std::vector<int64_t>{5}));
  EXPECT_GE(cache.digest_mismatches(), 1u);
  // Parents must be older elites; a recipe whose parent it lacks cannot be rebuilt.
  EXPECT_FALSE(cache.add_recipe(7, 0, 6, recipe(6, 1, a, a, c3, 1)));
  EXPECT_FALSE(cache.add_recipe(7, 0, 6, recipe(1, 9, a, a, c3, 1)));
  ASSERT_TRUE(cache.add_recipe(7, 0, 10, recipe(1, 9, a, b, c3, 1)));
  EXPECT_TRUE(cache.find(7, 0, {10}, {digest(c3)}, 3, lower.data(), upper.data(), missing).empty());
}

// A worker's first unit may come generations into the run: the recipes it heard before it
// knew the task's bounds must still be rebuilt, though the archive has replaced their parents.
TEST(ParentCache, RecipesHeardBeforeTheBoundsOutliveTheirRetiredParents) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{0.1f, 0.2f, 0.3f}, b{-0.3f, 0.0f, 0.4f}, &lower = kLower, &upper = kUpper;
  cache.add(7, 0, 1, a.data(), 3);
  cache.add(7, 0, 2, b.data(), 3);
  std::vector<float> c3;
  ASSERT_TRUE(cache.add_recipe(7, 0, 3, recipe(1, 2, a, b, c3, 11)));
  cache.retire(7, 0, {1, 2});  // elite 3 replaced both in the archive
  cache.set_bounds(lower, upper);
  std::vector<int64_t> missing;
  const auto found = cache.find(7, 0, {3}, {digest(c3)}, 3, lower.data(), upper.data(), missing);
  ASSERT_EQ(found.size(), 1u) << "the recipe's parents went before it could be rebuilt";
  EXPECT_EQ(*found[0], c3);
  // Once the bounds are known the retired parents are gone, and later retirements go at once.
  EXPECT_TRUE(cache.find(7, 0, {1}, {digest(a)}, 3, lower.data(), upper.data(), missing).empty());
  cache.retire(7, 0, {3});
  EXPECT_TRUE(cache.find(7, 0, {3}, {digest(c3)}, 3, lower.data(), upper.data(), missing).empty());
  EXPECT_EQ(cache.bytes(), 0u);
}

// A worker rebuilds the elites its units name, and an elite whose parent the archive
// replaces before any unit named it, not every elite it hears of.
TEST(ParentCache, RebuildsARecipeWhenAUnitNeedsItOrBeforeItsParentGoes) {
  ParentCache cache(1 << 20);
  const std::vector<float> a{0.1f, 0.2f, 0.3f}, b{-0.3f, 0.0f, 0.4f}, &lower = kLower, &upper = kUpper;
  cache.set_bounds(lower, upper);
  cache.add(7, 0, 1, a.data(), 3);
  cache.add(7, 0, 2, b.data(), 3);
  std::vector<float> c3, c4, c5;
  ASSERT_TRUE(cache.add_recipe(7, 0, 3, recipe(1, 2, a, b, c3, 11)));
  ASSERT_TRUE(cache.add_recipe(7, 0, 4, recipe(1, 2, a, b, c4, 12)));
  ASSERT_TRUE(cache.add_recipe(7, 0, 5, recipe(3, 2, c3, b, c5, 13)));  // a child of a recipe
  EXPECT_EQ(cache.rebuilt(), 0u) << "rebuilt before anything needed them";
  std::vector<int64_t> missing;
  auto found = cache.find(7, 0, {3}, {digest(c3)}, 3, lower.data(), upper.data(), missing);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(*found[0], c3);
  EXPECT_EQ(cache.rebuilt(), 1u);
  cache.retire(7, 0, {2});  // elites 4 and 5 are rebuilt before their parent goes
  EXPECT_EQ(cache.rebuilt(), 3u);
  cache.retire(7, 0, {1, 3});
  found = cache.find(7, 0, {4, 5}, {digest(c4), digest(c5)}, 3, lower.data(), upper.data(), missing);
  ASSERT_EQ(found.size(), 2u) << "missing " << missing.size();
  EXPECT_EQ(*found[0], c4);
  EXPECT_EQ(*found[1], c5);
  EXPECT_EQ(cache.rebuilt(), 3u);
  EXPECT_EQ(cache.bytes(), 2 * 3 * sizeof(float));
}

}  // namespace
}  // namespace qdfleet
