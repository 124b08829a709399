// Counter-based random numbers with defined arithmetic.
//
// Every draw is a pure function of (key, counter): the value at position i of stream `key`
// is mix64(key + (i + 1) * golden_gamma) (the SplitMix64 output function). Nothing
// depends on the standard library's distributions, so the master and every worker draw
// exactly the same numbers from the same key, and a stream's whole state is two integers.
#pragma once

#include <cstddef>
#include <cstdint>

namespace qdfleet {

// SplitMix64's finaliser: a bijective 64-bit mixer.
constexpr uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

constexpr uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ULL;

// The i-th 64-bit value of stream `key`.
constexpr uint64_t stream_value(uint64_t key, uint64_t i) {
  return mix64(key + (i + 1) * kGoldenGamma);
}

// A key for a sub-stream named by `tag` under `parent` (e.g. seed -> generation -> index).
constexpr uint64_t derive_key(uint64_t parent, uint64_t tag) {
  return mix64(mix64(parent ^ 0x6A09E667F3BCC909ULL) + tag * kGoldenGamma);
}
template <typename... Tags>
constexpr uint64_t derive_key(uint64_t parent, uint64_t tag, Tags... more) {
  return derive_key(derive_key(parent, tag), static_cast<uint64_t>(more)...);
}

// Fixed tags for the streams the project uses, so two purposes never share one.
enum class Stream : uint64_t {
  kVariation = 1,  // emitter draws of one generation
  kEpisode = 2,    // per-candidate episode seeds
  kCvt = 3,        // CVT sample points and k-means++ seeding
  kInit = 4,       // initial population
  kEs = 5,         // ES emitters: initial means and perturbation noise
  kReevaluation = 6,  // corrected metrics: the re-evaluation's episode seeds
  kLearner = 7,    // deep-RL learners: network initialisation, training and PG batches
};

// Writes n standard normal floats: element j is a pure function of (key, counter + j / 2)
// (Box-Muller on one 64-bit value per pair), computed with Eigen's vectorised float
// log/sin/cos, so the result does not depend on how a caller splits its draws.
void fill_normal(uint64_t key, uint64_t counter, float* out, size_t n);

// A stream: a key and a position. Cheap to copy; its state is (key, counter).
class Rng {
 public:
  explicit Rng(uint64_t key, uint64_t counter = 0) : key_(key), counter_(counter) {}

  uint64_t next_u64() { return stream_value(key_, counter_++); }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform integer in [0, n) (Lemire's multiply-shift; bias below 2^-40 for n < 2^24).
  uint64_t index(uint64_t n) {
    return static_cast<uint64_t>((static_cast<unsigned __int128>(next_u64()) * n) >> 64);
  }
  // n standard normals; consumes ceil(n / 2) positions.
  void normals(float* out, size_t n) {
    fill_normal(key_, counter_, out, n);
    counter_ += (n + 1) / 2;
  }

  uint64_t key() const { return key_; }
  uint64_t counter() const { return counter_; }

 private:
  uint64_t key_;
  uint64_t counter_;
};

}  // namespace qdfleet
