// The fleet's LCM wire types seen from outside the fleet (monitors, log readers): which
// type an encoded message is, and decoding that tolerates the HMAC tag a fleet started with
// --key-file appends to every message. Readers here cannot check the tag (they hold no
// key); the master and workers do.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "qdwire/agent_blob_t.hpp"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/learner_chunk_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/train_result_t.hpp"
#include "qdwire/train_unit_t.hpp"
#include "qdwire/trajectory_chunk_t.hpp"
#include "qdwire/variation_result_t.hpp"
#include "qdwire/variation_unit_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {

enum class WireType {
  kUnknown,
  kEvalBatch,
  kEvalResult,
  kTrajectoryChunk,
  kMasterStatus,
  kWorkRequest,
  kWorkerHeartbeat,
  kLearnerChunk,
  kVariationUnit,
  kVariationResult,
  kParentGenotypes,
  kAgentBlob,
  kTrainUnit,
  kTrainResult
};

// The type whose LCM fingerprint opens `data` (kUnknown when none, or fewer than 8 bytes).
WireType identify_wire_type(const uint8_t* data, size_t size);
// "eval_batch_t", ..., or "?" for kUnknown.
const char* wire_type_name(WireType type);

enum class Decoded { kNo, kExact, kTagged };

// kExact when the message decodes to exactly `size` bytes; kTagged when it decodes to
// exactly size - 32 (a trailing HMAC-SHA256 tag, not verified); kNo otherwise.
template <class Msg>
Decoded decode_lenient(const uint8_t* data, size_t size, Msg& out) {
  if (size > static_cast<size_t>(INT32_MAX)) return Decoded::kNo;
  const int n = static_cast<int>(size);
  const int used = out.decode(data, 0, n);
  if (used == n) return Decoded::kExact;
  // LCM's decode reads only what the type needs, so a tagged message decodes to size - 32.
  constexpr int kTag = 32;
  if (n >= kTag && used == n - kTag) return Decoded::kTagged;
  return Decoded::kNo;
}

// Identifies and decodes a message of any wire type (the decoded value is discarded).
Decoded decode_any(const uint8_t* data, size_t size, WireType* type = nullptr);

}  // namespace qdfleet
