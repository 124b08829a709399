// What a config will allocate, estimated before anything is: the archive (and its copies
// in a checkpoint), the CVT set-up (k-means points and bounds), one generation's candidates
// on their way to the workers and back, and the emitter's own state. A config the machine
// cannot hold is refused up front, with the estimate, instead of failing minutes later in
// an allocation.
#pragma once

#include <cstdint>
#include <string>

#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"

namespace qdfleet {

struct MemoryEstimate {
  uint64_t cells = 0;
  uint64_t archive_bytes = 0;     // elites, descriptors, genotypes, cell bookkeeping
  uint64_t checkpoint_bytes = 0;  // a full archive's checkpoint message and its bytes
  uint64_t cvt_setup_bytes = 0;   // k-means, freed before the archive is allocated
  uint64_t batch_bytes = 0;       // a generation's candidates, units, messages and results
  uint64_t emitter_bytes = 0;
  // The largest checkpoint message (archive and emitter state, its attachments apart);
  // every run writes one at its end, whatever checkpoint_every says.
  uint64_t checkpoint_message_bytes = 0;
  // The emitter's state and attachments in checkpoint_bytes.
  uint64_t emitter_checkpoint_bytes = 0;
  // The emitter's own advice (EmitterFootprint::memory_advice), given when the estimate
  // would fit without the emitter's state, and for a checkpoint too large.
  std::string emitter_advice;
  // The most held at once: the CVT set-up, or the run itself.
  uint64_t peak_bytes() const;
  // "archive 1.2 GB (... cells), checkpoint ..., ...": the parts that matter.
  std::string describe() const;
};

// Throws ConfigError on a config validate_config refuses.
MemoryEstimate estimate_memory(const config::ExperimentConfig& config, const TaskSpec& spec);

// The memory this process may use: physical memory, or the cgroup's limit when lower.
uint64_t machine_memory_bytes();

// A checkpoint's message is a protobuf message, which cannot exceed 2 GiB (its attachments
// are not part of it).
constexpr uint64_t kMaxCheckpointMessageBytes = (2ull << 30) - (64ull << 20);

// Throws ConfigError with the estimate when its peak exceeds `limit_bytes` (0: the
// machine's memory, as machine_memory_bytes()), or when its checkpoints would exceed
// kMaxCheckpointMessageBytes.
void check_memory(const MemoryEstimate& estimate, uint64_t limit_bytes);

// "8G", "512M", "1.5T", "123456" (bytes; K, M, G, T are powers of 1024). Throws ConfigError.
uint64_t parse_bytes(const std::string& text, const std::string& option);
// "1.5 GiB".
std::string format_bytes(uint64_t bytes);

}  // namespace qdfleet
