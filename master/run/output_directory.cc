#include "master/run/output_directory.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/config_error.h"
#include "master/run/checkpoint.h"

namespace qdfleet {

namespace {

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace

void make_dirs(const std::string& dir, const std::string& option) {
  std::string partial;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      if (!partial.empty() && ::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST)
        throw ConfigError(option + ": cannot create " + partial + ": " + std::strerror(errno));
    }
    if (i < dir.size()) partial += dir[i];
  }
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw ConfigError(option + ": " + dir + " is not a directory");
}

OutputDirectory::OutputDirectory(std::string path, Use use, bool overwrite, int64_t run_id)
    : path_(std::move(path)) {
  make_dirs(path_, "--out");
  const std::string lock = path_ + "/.lock";
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0)
    throw ConfigError("--out: cannot write in " + path_ + ": " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {0};
    const ssize_t n = ::pread(lock_fd_, pid, sizeof pid - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw ConfigError("--out: " + path_ + " is in use by another qdfleet process" +
                      (n > 0 ? " (pid " + std::string(pid, static_cast<size_t>(n)) + ")" : "") +
                      "; give another --out");
  }
  const std::string pid = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, pid.data(), pid.size(), 0) < 0) {
    // The lock is held; the pid is only for the message above.
  }

  const std::string checkpoint = path_ + "/checkpoint.pb";
  const bool has_checkpoint = exists(checkpoint);
  const bool has_run = has_checkpoint || exists(path_ + "/metrics.csv");
  switch (use) {
    case Use::kNewRun:
      if (has_run && !overwrite)
        throw ConfigError("--out: " + path_ + " holds a run" +
                          (has_checkpoint ? "; continue it with --continue (this command) or --resume " + checkpoint
                                          : "") +
                          ", or start a new one there with --overwrite (its files are replaced), "
                          "or give another --out");
      break;
    case Use::kResume:
      if (has_checkpoint && checkpoint_run_id(checkpoint) != run_id)
        throw ConfigError("--out: " + path_ + " holds another run than the one resumed; give "
                          "the checkpoint's own directory or an empty --out");
      break;
    case Use::kResults:
      if (has_checkpoint && !overwrite)
        throw ConfigError("--out: " + path_ + " holds earlier results; give another --out, "
                          "or --overwrite to replace them");
      break;
  }
}

OutputDirectory::~OutputDirectory() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
}

}  // namespace qdfleet
