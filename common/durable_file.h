// Files a run must not lose or damage: written whole or not at all (a checkpoint, a rewritten
// metrics.csv), or appended so that the file always holds a prefix of what was asked for (a
// write the disk refused is kept and retried, never half-dropped).
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace qdfleet {

// A file the run needs could not be written (disk full, read-only, I/O error). The programs
// report it as "error: ..." with exit code 1; the run stops cleanly with its last checkpoint.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `bytes` to `path` through a temporary file beside it (unique to this process),
// fsynced and renamed over `path`; the directory is fsynced too. On failure `path` is
// untouched and the temporary removed. Throws OutputError.
void write_file_atomically(const std::string& path, const std::string& bytes);
// The same with the file's bytes given in parts, written one after the other (no copy of
// them is made).
void write_file_atomically(const std::string& path, const std::vector<std::string_view>& parts);

// An append-only file whose writes are checked: text given to append() is queued, write()
// pushes the queue to the disk and returns false (error() says why) when the disk refused
// part of it, which stays queued for the next write().
class AppendFile {
 public:
  AppendFile() = default;
  ~AppendFile();
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;

  // Opens `path` for appending (created if missing). Throws OutputError.
  void open(const std::string& path);
  bool is_open() const { return fd_ >= 0; }
  void append(const std::string& text) { queued_ += text; }
  bool write();
  bool pending() const { return !queued_.empty(); }
  const std::string& error() const { return error_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::string queued_;
  std::string error_;
};

}  // namespace qdfleet
