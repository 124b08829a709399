#include "common/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

namespace qdfleet {
namespace {

constexpr uint64_t kSeed = 20240611;

// SplitMix64's published outputs for seed 1234567 (Steele, Lea & Flood's generator; the
// values of Rosetta Code's "Pseudo-random numbers/Splitmix64"): stream 1234567 is exactly
// SplitMix64 started from that state.
TEST(RngTest, StreamIsSplitMix64) {
  const uint64_t published[] = {6457827717110365317ULL, 3203168211198807973ULL,
                                9817491932198370423ULL, 4593380528125082431ULL,
                                16408922859458223821ULL};
  Rng rng(1234567);
  for (uint64_t want : published) EXPECT_EQ(rng.next_u64(), want);
}

// Box-Muller as documented (u1 = (v >> 40) + 1, u2 = low 24 bits, both / 2^24; angle
// 2 pi u2 - pi), computed by hand in double precision for the first three values of stream
// 1234567: float log/sin/cos may differ in the last bits only.
TEST(RngTest, NormalsAreBoxMullerOfTheStream) {
  const double by_hand[] = {-1.413759673, -0.316974848, 0.884565084,
                            -1.648950961, -1.061925899, 0.365729072};
  float z[6];
  fill_normal(1234567, 0, z, 6);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(z[i], by_hand[i], 2e-6) << i;
}

TEST(RngTest, SameKeyGivesSameStream) {
  Rng a(derive_key(kSeed, 1)), b(derive_key(kSeed, 1));
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.next_u64(), b.next_u64());
}

TEST(RngTest, StreamIsAPureFunctionOfKeyAndCounter) {
  const uint64_t key = derive_key(kSeed, 2);
  Rng rng(key);
  for (uint64_t i = 0; i < 100; ++i) ASSERT_EQ(rng.next_u64(), stream_value(key, i));
  EXPECT_EQ(rng.counter(), 100u);
  // Resuming from a saved (key, counter) continues the same stream.
  Rng resumed(key, 100);
  EXPECT_EQ(resumed.next_u64(), stream_value(key, 100));
}

TEST(RngTest, DifferentKeysGiveDifferentStreams) {
  Rng a(derive_key(kSeed, 1)), b(derive_key(kSeed, 2));
  int equal = 0;
  for (int i = 0; i < 1000; ++i) equal += a.next_u64() == b.next_u64();
  EXPECT_EQ(equal, 0);
}

TEST(RngTest, DeriveKeyTagsAndParentsGiveDistinctKeys) {
  std::set<uint64_t> keys;
  for (uint64_t tag = 0; tag < 1000; ++tag) keys.insert(derive_key(kSeed, tag));
  for (uint64_t parent = 0; parent < 1000; ++parent) keys.insert(derive_key(parent, 7));
  EXPECT_EQ(keys.size(), 2000u);
  EXPECT_NE(derive_key(kSeed, 1), kSeed);
  // The variadic form is the nested one.
  EXPECT_EQ(derive_key(kSeed, 3, 4, 5), derive_key(derive_key(derive_key(kSeed, 3), 4), 5));
  EXPECT_NE(derive_key(kSeed, 3, 4), derive_key(kSeed, 4, 3));
}

TEST(RngTest, FillNormalDoesNotDependOnHowDrawsAreSplit) {
  const uint64_t key = derive_key(kSeed, 3);
  std::vector<float> whole(256), split(256);
  fill_normal(key, 0, whole.data(), 256);
  // Element j comes from pair counter + j / 2: 100 elements use pairs 0..49, so the rest
  // starts at pair 50.
  fill_normal(key, 0, split.data(), 100);
  fill_normal(key, 50, split.data() + 100, 156);
  for (int j = 0; j < 256; ++j) ASSERT_EQ(whole[j], split[j]) << "element " << j;

  // An odd count ends on the first half of a pair; it is still element j of the stream.
  std::vector<float> odd(101);
  fill_normal(key, 0, odd.data(), 101);
  for (int j = 0; j < 101; ++j) ASSERT_EQ(whole[j], odd[j]) << "element " << j;

  // Starting mid-stream gives the same values as the matching slice of a long draw.
  std::vector<float> tail(20);
  fill_normal(key, 64, tail.data(), 20);
  for (int j = 0; j < 20; ++j) ASSERT_EQ(whole[128 + j], tail[j]) << "element " << j;
}

TEST(RngTest, NormalsConsumeWholePairs) {
  const uint64_t key = derive_key(kSeed, 4);
  std::vector<float> reference(8);
  fill_normal(key, 0, reference.data(), 8);
  Rng rng(key);
  float first[3], second[3];
  rng.normals(first, 3);  // pairs 0 and 1; the second half of pair 1 is discarded
  EXPECT_EQ(rng.counter(), 2u);
  rng.normals(second, 3);  // pairs 2 and 3
  EXPECT_EQ(rng.counter(), 4u);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(first[j], reference[j]);
    EXPECT_EQ(second[j], reference[4 + j]);
  }
}

TEST(RngTest, NormalsHaveStandardMoments) {
  constexpr int kCount = 1000000;
  std::vector<float> x(kCount);
  fill_normal(derive_key(kSeed, 5), 0, x.data(), kCount);
  double sum = 0, sum_sq = 0, sum_4 = 0;
  int beyond_two = 0;
  for (float v : x) {
    ASSERT_TRUE(std::isfinite(v));
    sum += v;
    sum_sq += static_cast<double>(v) * v;
    sum_4 += std::pow(static_cast<double>(v), 4);
    beyond_two += std::abs(v) > 2.0f;
  }
  const double mean = sum / kCount;
  const double variance = sum_sq / kCount - mean * mean;
  // Standard errors: mean 1e-3, variance 1.4e-3, fourth moment ~1e-2, tail 2.1e-4.
  // Tolerances are five of them.
  EXPECT_NEAR(mean, 0.0, 5e-3);
  EXPECT_NEAR(variance, 1.0, 7e-3);
  EXPECT_NEAR(sum_4 / kCount, 3.0, 5e-2);
  EXPECT_NEAR(static_cast<double>(beyond_two) / kCount, 0.0455, 1.1e-3);
}

TEST(RngTest, UniformIsInUnitInterval) {
  Rng rng(derive_key(kSeed, 6));
  double sum = 0;
  for (int i = 0; i < 100000; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / 100000, 0.5, 5e-3);  // standard error 9e-4
}

TEST(RngTest, IndexStaysInRange) {
  Rng rng(derive_key(kSeed, 7));
  for (uint64_t n : {uint64_t{1}, uint64_t{2}, uint64_t{7}, uint64_t{1000}, uint64_t{1} << 33}) {
    for (int i = 0; i < 10000; ++i) ASSERT_LT(rng.index(n), n) << "n = " << n;
  }
}

TEST(RngTest, IndexIsRoughlyUniform) {
  constexpr int kBins = 10;
  constexpr int kDraws = 100000;
  Rng rng(derive_key(kSeed, 8));
  std::vector<int> counts(kBins, 0);
  for (int i = 0; i < kDraws; ++i) ++counts[rng.index(kBins)];
  const double expected = static_cast<double>(kDraws) / kBins;
  double chi_square = 0;
  for (int c : counts) chi_square += (c - expected) * (c - expected) / expected;
  // 9 degrees of freedom: P(chi^2 > 40) < 1e-5.
  EXPECT_LT(chi_square, 40.0);
  for (int c : counts) EXPECT_GT(c, 0);
}

}  // namespace
}  // namespace qdfleet
