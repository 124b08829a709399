#include "common/rng.h"

#include <Eigen/Core>
#include <algorithm>

namespace qdfleet {

namespace {
// Pairs per chunk: whole chunks of 64 pairs while at least that many are wanted, then
// chunks of 8. A chunk's arrays are whole numbers of the widest packet Eigen uses here (8
// floats with AVX), and the packet functions work lane by lane, so an element's value does
// not depend on the chunk it was computed in, nor on n; a short draw (an isoline's one
// line step) costs 16 values instead of 128.
constexpr int kPairs = 64, kSmallPairs = 8;
constexpr float kTwoPi = 6.28318530717958647692f;

// Elements [0, n) of the pairs from `pair` on, n <= 2 * kChunkPairs.
template <int kChunkPairs>
void fill_chunk(uint64_t key, uint64_t pair, float* out, size_t n) {
  using Chunk = Eigen::Array<float, kChunkPairs, 1>;
  Chunk u1, u2;
  for (int j = 0; j < kChunkPairs; ++j) {
    const uint64_t v = stream_value(key, pair + j);
    // u1 in (0, 1] so log(u1) is finite; u2 in [0, 1).
    u1[j] = static_cast<float>((v >> 40) + 1) * 0x1.0p-24f;
    u2[j] = static_cast<float>(v & 0xFFFFFFu) * 0x1.0p-24f;
  }
  const Chunk r = (-2.0f * u1.log()).sqrt();
  const Chunk theta = kTwoPi * u2 - 3.14159265358979323846f;
  const Chunk c = r * theta.cos();
  const Chunk s = r * theta.sin();
  size_t written = 0;
  for (int j = 0; j < kChunkPairs && written < n; ++j) {
    out[written++] = c[j];
    if (written < n) out[written++] = s[j];
  }
}
}  // namespace

void fill_normal(uint64_t key, uint64_t counter, float* out, size_t n) {
  size_t written = 0;
  uint64_t pair = counter;
  for (; n - written >= 2 * kPairs; written += 2 * kPairs, pair += kPairs) fill_chunk<kPairs>(key, pair, out + written, 2 * kPairs);
  for (; written < n; written += 2 * kSmallPairs, pair += kSmallPairs)
    fill_chunk<kSmallPairs>(key, pair, out + written, std::min<size_t>(2 * kSmallPairs, n - written));
}

}  // namespace qdfleet
