// Checkpoint files: atomic write (temp file, fsync, rename, fsync of the directory) and a
// read that reports what is wrong with a bad file.
#pragma once

#include <string>

#include "proto/checkpoint.pb.h"

namespace qdfleet {

// 2: policy genotypes are raw network parameters and the hexapod has 24 genes; format 1
// (genes in units of their initialisation limit, clipped) is refused, not misread.
constexpr uint32_t kCheckpointFormat = 2;

// Throws std::runtime_error when the file cannot be written (the old file is kept).
void write_checkpoint(const checkpoint::Checkpoint& checkpoint, const std::string& path);
// Throws ConfigError when the file is missing, unreadable, or not a checkpoint.
checkpoint::Checkpoint read_checkpoint(const std::string& path);

}  // namespace qdfleet
