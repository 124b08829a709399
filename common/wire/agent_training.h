// The format of PBT agents trained on the workers (proto/lcm/agent_blob_t.lcm,
// train_unit_t.lcm, train_result_t.lcm): the checks each side makes of what the other sent,
// the cutting of byte strings into pieces, and the names of buffers.
#pragma once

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

// The pieces of `bytes`, of at most max_bytes each on the wire.
std::vector<qdwire::agent_blob_t> blob_pieces(int64_t run_id, int32_t epoch, int8_t kind, const std::string& digest,
                                              const std::string& bytes, int max_bytes);
// Whether a decoded message is consistent: array sizes, counts, settings and names in range,
// a reply address that is empty or valid.
bool well_formed(const qdwire::agent_blob_t& piece);
bool well_formed(const qdwire::train_unit_t& unit);
bool well_formed(const qdwire::train_result_t& result);

}  // namespace qdfleet
