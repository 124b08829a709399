#include "common/rng.h"

#include <Eigen/Core>
#include <algorithm>

namespace qdfleet {

namespace {
// Pairs per chunk. Chunks are always computed whole, so every element goes through the same
// (vectorised) code path whatever n is.
constexpr int kPairs = 64;
using Chunk = Eigen::Array<float, kPairs, 1>;
constexpr float kTwoPi = 6.28318530717958647692f;
}  // namespace

void fill_normal(uint64_t key, uint64_t counter, float* out, size_t n) {
  Chunk u1, u2;
  size_t written = 0;
  uint64_t pair = counter;
  while (written < n) {
    for (int j = 0; j < kPairs; ++j) {
      const uint64_t v = stream_value(key, pair + j);
      // u1 in (0, 1] so log(u1) is finite; u2 in [0, 1).
      u1[j] = static_cast<float>((v >> 40) + 1) * 0x1.0p-24f;
      u2[j] = static_cast<float>(v & 0xFFFFFFu) * 0x1.0p-24f;
    }
    const Chunk r = (-2.0f * u1.log()).sqrt();
    const Chunk theta = kTwoPi * u2 - 3.14159265358979323846f;
    const Chunk c = r * theta.cos();
    const Chunk s = r * theta.sin();
    for (int j = 0; j < kPairs && written < n; ++j) {
      out[written++] = c[j];
      if (written < n) out[written++] = s[j];
    }
    pair += kPairs;
  }
}

}  // namespace qdfleet
