#include "master/run/checkpoint.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/config_error.h"
#include "common/durable_file.h"
#include "common/sha256.h"

namespace qdfleet {

namespace {

// The checksum field as it ends a file whose other bytes hash to `digest` (a protobuf
// message may be continued by more fields: the file stays one Checkpoint).
std::string checksum_trailer(const Sha256& digest) {
  checkpoint::Checkpoint trailer;
  trailer.set_sha256(digest.data(), digest.size());
  return trailer.SerializeAsString();
}

}  // namespace

std::string checkpoint_bytes(const checkpoint::Checkpoint& checkpoint) {
  std::string bytes;
  bool serialized;
  if (checkpoint.has_sha256()) {  // a checkpoint read back: hash it without its old trailer
    checkpoint::Checkpoint body = checkpoint;
    body.clear_sha256();
    serialized = body.SerializeToString(&bytes);
  } else {
    serialized = checkpoint.SerializeToString(&bytes);  // no copy of a large archive
  }
  if (!serialized) throw std::runtime_error("cannot serialize checkpoint");
  return bytes + checksum_trailer(sha256(bytes));
}

void write_checkpoint(const checkpoint::Checkpoint& checkpoint, const std::string& path) {
  write_file_atomically(path, checkpoint_bytes(checkpoint));
}

checkpoint::Checkpoint parse_checkpoint(const std::string& bytes, const std::string& path) {
  const size_t trailer_size = checksum_trailer(Sha256{}).size();
  const bool whole =
      bytes.size() > trailer_size &&
      bytes.compare(bytes.size() - trailer_size, trailer_size,
                    checksum_trailer(sha256(bytes.data(), bytes.size() - trailer_size))) == 0;
  checkpoint::Checkpoint cp;
  const bool decoded = cp.ParseFromString(bytes);
  if (decoded && cp.format_version() == 1)
    throw ConfigError(path + ": checkpoint format 1 was written by an earlier qdfleet whose policy "
                             "genotypes were scaled and clipped and whose hexapod had 36 genes; "
                             "this version cannot resume or read it (rerun the experiment)");
  if (!whole)
    throw ConfigError(path + ": damaged checkpoint (" +
                      (decoded && cp.has_sha256() ? "its SHA-256 checksum does not match its contents"
                                                  : "no SHA-256 checksum at its end") +
                      ": truncated, altered or not a qdfleet checkpoint); use an intact copy");
  if (!decoded) throw ConfigError(path + ": not a qdfleet checkpoint (protobuf decode failed)");
  if (cp.format_version() != kCheckpointFormat)
    throw ConfigError(path + ": checkpoint format " + std::to_string(cp.format_version()) +
                      " is not supported (expected " + std::to_string(kCheckpointFormat) + ")");
  validate_checkpoint(cp, path);
  return cp;
}

checkpoint::Checkpoint read_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open checkpoint");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read checkpoint");
  return parse_checkpoint(ss.str(), path);
}

void validate_checkpoint(const checkpoint::Checkpoint& cp, const std::string& path) {
  const auto bad = [&](const std::string& what) { return ConfigError(path + ": invalid checkpoint: " + what); };
  if (!cp.has_config() || !cp.has_archive()) throw bad("no config or archive");
  const checkpoint::Archive& a = cp.archive();
  const uint64_t cells = a.cells(), d = a.descriptor_dim(), g = a.genotype_dim();
  if (cells == 0 || d == 0 || g == 0) throw bad("an archive with no cells, descriptor or genotype");
  if (static_cast<uint64_t>(a.centroids_size()) != cells * d) throw bad("centroids of the wrong size");
  const uint64_t filled = static_cast<uint64_t>(a.filled_cells_size());
  if (filled > cells) throw bad("more elites than cells");
  if (static_cast<uint64_t>(a.fitness_size()) != filled ||
      static_cast<uint64_t>(a.descriptors_size()) != filled * d ||
      static_cast<uint64_t>(a.genotypes_size()) != filled * g)
    throw bad("elite arrays of inconsistent sizes");
  std::vector<bool> seen(cells, false);
  for (uint64_t i = 0; i < filled; ++i) {
    const uint32_t cell = a.filled_cells(static_cast<int>(i));
    if (cell >= cells) throw bad("elite cell " + std::to_string(cell) + " out of range");
    if (seen[cell]) throw bad("cell " + std::to_string(cell) + " listed twice");
    seen[cell] = true;
  }
  const auto finite = [](const auto& field) {
    return std::all_of(field.begin(), field.end(), [](double x) { return std::isfinite(x); });
  };
  if (!finite(a.centroids())) throw bad("non-finite centroids");
  if (!finite(a.fitness())) throw bad("non-finite elite fitness");
  if (!finite(a.descriptors())) throw bad("non-finite elite descriptors");
  if (!finite(a.genotypes())) throw bad("non-finite elite genotypes");
  if (!std::isfinite(cp.loop_seconds()) || cp.loop_seconds() < 0) throw bad("invalid loop time");
  if (filled > cp.evaluations()) throw bad("more elites than evaluations");
}

std::string archive_digest(const checkpoint::Checkpoint& cp) { return hex(sha256(cp.archive().SerializeAsString()), 8); }

}  // namespace qdfleet
