#include "master/tools/wire_catalog.h"

namespace qdfleet {

namespace {

int64_t read_fingerprint(const uint8_t* data) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | data[i];  // LCM encodes big-endian
  return static_cast<int64_t>(v);
}

template <class Msg>
Decoded decode_as(const uint8_t* data, size_t size) {
  Msg m;
  return decode_lenient(data, size, m);
}

}  // namespace

WireType identify_wire_type(const uint8_t* data, size_t size) {
  if (size < 8) return WireType::kUnknown;
  const int64_t fp = read_fingerprint(data);
  if (fp == qdwire::eval_batch_t::getHash()) return WireType::kEvalBatch;
  if (fp == qdwire::eval_result_t::getHash()) return WireType::kEvalResult;
  if (fp == qdwire::trajectory_chunk_t::getHash()) return WireType::kTrajectoryChunk;
  if (fp == qdwire::master_status_t::getHash()) return WireType::kMasterStatus;
  if (fp == qdwire::work_request_t::getHash()) return WireType::kWorkRequest;
  if (fp == qdwire::worker_heartbeat_t::getHash()) return WireType::kWorkerHeartbeat;
  if (fp == qdwire::learner_chunk_t::getHash()) return WireType::kLearnerChunk;
  if (fp == qdwire::variation_unit_t::getHash()) return WireType::kVariationUnit;
  if (fp == qdwire::variation_result_t::getHash()) return WireType::kVariationResult;
  if (fp == qdwire::parent_genotypes_t::getHash()) return WireType::kParentGenotypes;
  if (fp == qdwire::agent_blob_t::getHash()) return WireType::kAgentBlob;
  if (fp == qdwire::train_unit_t::getHash()) return WireType::kTrainUnit;
  if (fp == qdwire::train_result_t::getHash()) return WireType::kTrainResult;
  return WireType::kUnknown;
}

const char* wire_type_name(WireType type) {
  switch (type) {
    case WireType::kEvalBatch: return "eval_batch_t";
    case WireType::kEvalResult: return "eval_result_t";
    case WireType::kTrajectoryChunk: return "trajectory_chunk_t";
    case WireType::kMasterStatus: return "master_status_t";
    case WireType::kWorkRequest: return "work_request_t";
    case WireType::kWorkerHeartbeat: return "worker_heartbeat_t";
    case WireType::kLearnerChunk: return "learner_chunk_t";
    case WireType::kVariationUnit: return "variation_unit_t";
    case WireType::kVariationResult: return "variation_result_t";
    case WireType::kParentGenotypes: return "parent_genotypes_t";
    case WireType::kAgentBlob: return "agent_blob_t";
    case WireType::kTrainUnit: return "train_unit_t";
    case WireType::kTrainResult: return "train_result_t";
    case WireType::kUnknown: break;
  }
  return "?";
}

Decoded decode_any(const uint8_t* data, size_t size, WireType* type) {
  const WireType t = identify_wire_type(data, size);
  if (type) *type = t;
  switch (t) {
    case WireType::kEvalBatch: return decode_as<qdwire::eval_batch_t>(data, size);
    case WireType::kEvalResult: return decode_as<qdwire::eval_result_t>(data, size);
    case WireType::kTrajectoryChunk: return decode_as<qdwire::trajectory_chunk_t>(data, size);
    case WireType::kMasterStatus: return decode_as<qdwire::master_status_t>(data, size);
    case WireType::kWorkRequest: return decode_as<qdwire::work_request_t>(data, size);
    case WireType::kWorkerHeartbeat: return decode_as<qdwire::worker_heartbeat_t>(data, size);
    case WireType::kLearnerChunk: return decode_as<qdwire::learner_chunk_t>(data, size);
    case WireType::kVariationUnit: return decode_as<qdwire::variation_unit_t>(data, size);
    case WireType::kVariationResult: return decode_as<qdwire::variation_result_t>(data, size);
    case WireType::kParentGenotypes: return decode_as<qdwire::parent_genotypes_t>(data, size);
    case WireType::kAgentBlob: return decode_as<qdwire::agent_blob_t>(data, size);
    case WireType::kTrainUnit: return decode_as<qdwire::train_unit_t>(data, size);
    case WireType::kTrainResult: return decode_as<qdwire::train_result_t>(data, size);
    case WireType::kUnknown: break;
  }
  return Decoded::kNo;
}

}  // namespace qdfleet
