#include "master/run/checkpoint.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "common/config_error.h"
#include "common/durable_file.h"
#include "common/sha256.h"

namespace qdfleet {

namespace {

constexpr char kAttachedTag[8] = {'Q', 'D', 'A', 'T', 'T', 'A', 'C', 'H'};
constexpr size_t kFooterSize = 16;  // the message's size, then the tag

// The checksum field as it ends a file whose other bytes hash to `digest` (a protobuf
// message may be continued by more fields: the file stays one Checkpoint).
std::string checksum_trailer(const Sha256& digest) {
  checkpoint::Checkpoint trailer;
  trailer.set_sha256(digest.data(), digest.size());
  return trailer.SerializeAsString();
}

// A file's parts: the attachments, then the message with its checksum (and the footer).
struct FileParts {
  google::protobuf::RepeatedPtrField<std::string> attachments;
  std::string message;
  std::vector<std::string_view> views() const {
    std::vector<std::string_view> v(attachments.begin(), attachments.end());
    v.emplace_back(message);
    return v;
  }
};

FileParts file_parts(checkpoint::Checkpoint cp) {
  FileParts parts;
  cp.clear_sha256();  // a checkpoint read back has its old checksum and attachment list
  cp.clear_attachment_info();
  parts.attachments.Swap(cp.mutable_attachments());
  for (const std::string& a : parts.attachments) {
    checkpoint::Attachment* info = cp.add_attachment_info();
    info->set_size(a.size());
    const Sha256 digest = sha256(a);
    info->set_sha256(digest.data(), digest.size());
  }
  if (!cp.SerializeToString(&parts.message)) throw std::runtime_error("cannot serialize checkpoint");
  parts.message += checksum_trailer(sha256(parts.message));
  if (!parts.attachments.empty()) {
    uint64_t size = parts.message.size();
    for (int i = 0; i < 8; ++i, size >>= 8) parts.message.push_back(static_cast<char>(size & 0xff));
    parts.message.append(kAttachedTag, sizeof(kAttachedTag));
  }
  return parts;
}

ConfigError damaged(const std::string& path, const std::string& why) {
  return ConfigError(path + ": damaged checkpoint (" + why +
                     ": truncated, altered or not a qdfleet checkpoint); use an intact copy");
}

// The message of a file (or the whole of a file without attachments).
checkpoint::Checkpoint parse_message(const std::string& bytes, const std::string& path) {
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
    throw damaged(path, decoded && cp.has_sha256() ? "its SHA-256 checksum does not match its contents"
                                                   : "no SHA-256 checksum at its end");
  if (!decoded) throw ConfigError(path + ": not a qdfleet checkpoint (protobuf decode failed)");
  if (cp.format_version() != kCheckpointFormat)
    throw ConfigError(path + ": checkpoint format " + std::to_string(cp.format_version()) +
                      " is not supported (expected " + std::to_string(kCheckpointFormat) + ")");
  return cp;
}

// `read(offset, size, out)` puts the file's bytes [offset, offset + size) in `out`.
using ReadRange = std::function<void(uint64_t offset, uint64_t size, std::string& out)>;

// A file's message, which starts at byte `offset`, and whether attachments precede it.
// Throws ConfigError when the footer cannot be right.
struct FileMessage {
  std::string bytes;
  uint64_t offset = 0;
  bool attached = false;
};
FileMessage read_message(uint64_t size, const ReadRange& read, const std::string& path) {
  FileMessage m;
  std::string footer;
  if (size >= kFooterSize) read(size - kFooterSize, kFooterSize, footer);
  uint64_t message_size = size;
  if (footer.size() == kFooterSize && std::string_view(footer).substr(8) == std::string_view(kAttachedTag, 8)) {
    message_size = 0;
    for (int i = 7; i >= 0; --i) message_size = (message_size << 8) | static_cast<uint8_t>(footer[i]);
    const uint64_t body = size - kFooterSize;
    if (message_size > body) throw damaged(path, "its message is larger than the file");
    m.offset = body - message_size;
    m.attached = true;
  }
  read(m.offset, message_size, m.bytes);
  return m;
}

checkpoint::Checkpoint parse_file(uint64_t size, const ReadRange& read, const std::string& path) {
  const FileMessage message = read_message(size, read, path);
  checkpoint::Checkpoint cp = parse_message(message.bytes, path);
  if (!message.attached) {
    if (cp.attachment_info_size() > 0 || cp.attachments_size() > 0)
      throw damaged(path, "it lists attachments it does not hold");
    validate_checkpoint(cp, path);
    return cp;
  }
  const auto mismatch = [&] { return damaged(path, "its attachments do not add up to the bytes before its message"); };
  uint64_t attached = 0;  // never more than message.offset, so never wraps
  for (const checkpoint::Attachment& a : cp.attachment_info()) {
    if (a.size() > message.offset - attached) throw mismatch();
    attached += a.size();
  }
  if (cp.attachments_size() > 0 || attached != message.offset) throw mismatch();
  uint64_t offset = 0;
  for (int i = 0; i < cp.attachment_info_size(); ++i) {
    const checkpoint::Attachment& a = cp.attachment_info(i);
    std::string* bytes = cp.add_attachments();
    read(offset, a.size(), *bytes);
    const Sha256 digest = sha256(*bytes);
    if (a.sha256() != std::string_view(reinterpret_cast<const char*>(digest.data()), digest.size()))
      throw damaged(path, "the SHA-256 checksum of attachment " + std::to_string(i) + " does not match its bytes");
    offset += a.size();
  }
  validate_checkpoint(cp, path);
  return cp;
}

// Opens the file at `path` for reading ranges of it; `size` is its size. Throws ConfigError.
ReadRange file_reader(const std::string& path, std::ifstream& in, uint64_t& size) {
  in.open(path, std::ios::binary | std::ios::ate);
  if (!in) throw ConfigError(path + ": cannot open checkpoint");
  const std::streamoff end = in.tellg();
  if (end < 0) throw ConfigError(path + ": cannot read checkpoint");
  size = static_cast<uint64_t>(end);
  return [&in, path](uint64_t offset, uint64_t n, std::string& out) {
    out.resize(n);
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(out.data(), static_cast<std::streamsize>(n));
    if (!in || static_cast<uint64_t>(in.gcount()) != n) throw ConfigError(path + ": cannot read checkpoint");
  };
}

}  // namespace

std::string checkpoint_bytes(checkpoint::Checkpoint checkpoint) {
  const FileParts parts = file_parts(std::move(checkpoint));
  std::string bytes;
  for (std::string_view part : parts.views()) bytes.append(part);
  return bytes;
}

void write_checkpoint(checkpoint::Checkpoint checkpoint, const std::string& path) {
  const FileParts parts = file_parts(std::move(checkpoint));
  write_file_atomically(path, parts.views());
}

checkpoint::Checkpoint parse_checkpoint(const std::string& bytes, const std::string& path) {
  return parse_file(
      bytes.size(), [&](uint64_t offset, uint64_t size, std::string& out) { out.assign(bytes, offset, size); }, path);
}

checkpoint::Checkpoint read_checkpoint(const std::string& path) {
  std::ifstream in;
  uint64_t size = 0;
  const ReadRange read = file_reader(path, in, size);
  return parse_file(size, read, path);
}

int64_t checkpoint_run_id(const std::string& path) {
  try {
    std::ifstream in;
    uint64_t size = 0;
    const ReadRange read = file_reader(path, in, size);
    checkpoint::Checkpoint cp;
    return cp.ParseFromString(read_message(size, read, path).bytes) ? cp.run_id() : 0;
  } catch (const ConfigError&) {
    return 0;
  }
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
