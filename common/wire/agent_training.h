// The format of PBT agents trained on the workers (proto/lcm/agent_blob_t.lcm,
// train_unit_t.lcm, train_result_t.lcm): the checks each side makes of what the other sent,
// the cutting of byte strings into pieces, and the names of buffers.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "qdwire/agent_blob_t.hpp"
#include "qdwire/train_result_t.hpp"
#include "qdwire/train_unit_t.hpp"

namespace qdfleet {
namespace agent_training {

// Hex SHA-256 of `bytes`: what a string is known by.
std::string digest_of(const std::string& bytes);
// The name of the buffer `base` with the transitions hashing to `transitions` appended.
std::string buffer_after(const std::string& base, const std::string& transitions);
// Whether `s` is a digest_of()'s form (64 lower-case hex characters).
bool is_digest(const std::string& s);

// Most names a stale answer lists.
constexpr int kMaxMissing = 4;
// Bytes of a string in a piece of at most max_bytes on the wire (its header is under 256).
int64_t piece_bytes(int max_bytes);

}  // namespace agent_training

// `header` once for each piece of `bytes` (a message with total, offset, n_bytes and bytes:
// agent_blob_t, train_result_t), its piece in it, at most max_bytes of string a piece; one
// empty piece for an empty string.
template <class Piece>
std::vector<Piece> cut_into_pieces(const Piece& header, const std::string& bytes, int max_bytes) {
  const int64_t per = agent_training::piece_bytes(max_bytes);
  const int64_t total = static_cast<int64_t>(bytes.size());
  std::vector<Piece> pieces;
  for (int64_t at = 0; at < total || (total == 0 && pieces.empty()); at += per) {
    Piece p = header;
    p.total = total;
    p.offset = at;
    const int64_t n = std::min(per, total - at);
    p.bytes.assign(bytes.begin() + at, bytes.begin() + at + n);
    p.n_bytes = static_cast<int32_t>(n);
    pieces.push_back(std::move(p));
  }
  return pieces;
}

// The pieces of `bytes`, of at most max_bytes each on the wire.
std::vector<qdwire::agent_blob_t> blob_pieces(int64_t run_id, int32_t epoch, int8_t kind, const std::string& digest,
                                              const std::string& bytes, int max_bytes);
// Whether a decoded message is consistent: array sizes, counts, settings and names in range,
// a reply address that is empty or valid.
bool well_formed(const qdwire::agent_blob_t& piece);
bool well_formed(const qdwire::train_unit_t& unit);
bool well_formed(const qdwire::train_result_t& result);

}  // namespace qdfleet
