// Checkpoint files: atomic write (temp file, fsync, rename, fsync of the directory) with a
// SHA-256 checksum as the last field, and a read that refuses any file whose checksum or
// contents do not hold, saying what is wrong.
#pragma once

#include <string>

#include "proto/checkpoint.pb.h"

namespace qdfleet {

// 2: policy genotypes are raw network parameters and the hexapod has 24 genes; format 1
// (genes in units of their initialisation limit, clipped) is refused, not misread.
constexpr uint32_t kCheckpointFormat = 2;

// The file's bytes: the checkpoint (its sha256 field cleared), then the checksum field.
std::string checkpoint_bytes(const checkpoint::Checkpoint& checkpoint);
// Throws OutputError when the file cannot be written (the old file is kept).
void write_checkpoint(const checkpoint::Checkpoint& checkpoint, const std::string& path);

// Throws ConfigError (naming `path`) unless `bytes` end with the SHA-256 of what precedes,
// decode as a checkpoint of this format and pass validate_checkpoint.
checkpoint::Checkpoint parse_checkpoint(const std::string& bytes, const std::string& path);
// parse_checkpoint of the file; also throws ConfigError when it is missing or unreadable.
checkpoint::Checkpoint read_checkpoint(const std::string& path);

// What a checkpoint must hold whatever its task: config and archive present; centroids,
// fitness, descriptor and genotype arrays of matching sizes and finite; elite cells in range
// and each listed once; no more elites than evaluations. (That each elite's descriptor
// falls in its cell, and that the sizes match the task, is Experiment::resume's check.)
void validate_checkpoint(const checkpoint::Checkpoint& cp, const std::string& path);

// The archive's digest: the first 64 bits of the SHA-256 of its stored message, in hex. Two
// archives are bit for bit the same exactly when their digests are (packed arrays serialize
// one way only).
std::string archive_digest(const checkpoint::Checkpoint& cp);

}  // namespace qdfleet
