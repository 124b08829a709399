// Checkpoint files: atomic write (temp file, fsync, rename, fsync of the directory) with a
// SHA-256 checksum as the last field, and a read that refuses any file whose checksum or
// contents do not hold, saying what is wrong.
//
// A checkpoint without attachments is its message alone, as protoc reads it. One with
// attachments (HasAttachments, emitter_capabilities.h: state larger than the 2 GiB a protobuf message
// may hold) is a file of
//   the attachments' bytes, one after the other,
//   the message, its attachments replaced by their sizes and SHA-256s (attachment_info),
//     ending with its checksum field,
//   the message's size (8 bytes, little-endian) and the tag "QDATTACH",
// so every byte is checked, and one rename still replaces the whole.
#pragma once

#include <string>

#include "proto/checkpoint.pb.h"

namespace qdfleet {

// 2: policy genotypes are raw network parameters and the hexapod has 24 genes; format 1
// (genes in units of their initialisation limit, clipped) is refused, not misread.
constexpr uint32_t kCheckpointFormat = 2;

// The file's bytes (its sha256 and attachment_info fields written anew).
std::string checkpoint_bytes(checkpoint::Checkpoint checkpoint);
// Writes the same bytes without copying the attachments (pass a temporary, or std::move).
// Throws OutputError when the file cannot be written (the old file is kept).
void write_checkpoint(checkpoint::Checkpoint checkpoint, const std::string& path);

// Throws ConfigError (naming `path`) unless `bytes` are a checkpoint file as above whose
// checksums hold, that decodes as a checkpoint of this format and passes
// validate_checkpoint. The attachments come back in the attachments field.
checkpoint::Checkpoint parse_checkpoint(const std::string& bytes, const std::string& path);
// parse_checkpoint of the file (read in place: a file of gigabytes is held once); also
// throws ConfigError when it is missing or unreadable.
checkpoint::Checkpoint read_checkpoint(const std::string& path);
// The run id in the message of the checkpoint file at `path`, none of the checks made (it
// tells runs apart); 0 when it cannot be read.
int64_t checkpoint_run_id(const std::string& path);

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
