#include "master/run/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/config_error.h"

namespace qdfleet {

namespace {
std::string errno_text() { return std::strerror(errno); }

void write_all(int fd, const std::string& data, const std::string& path) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("write " + path + ": " + errno_text());
    }
    done += static_cast<size_t>(n);
  }
}
}  // namespace

void write_checkpoint(const checkpoint::Checkpoint& checkpoint, const std::string& path) {
  std::string bytes;
  if (!checkpoint.SerializeToString(&bytes)) throw std::runtime_error("cannot serialize checkpoint");
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("open " + tmp + ": " + errno_text());
  try {
    write_all(fd, bytes, tmp);
    if (::fsync(fd) != 0) throw std::runtime_error("fsync " + tmp + ": " + errno_text());
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw std::runtime_error("rename " + tmp + " -> " + path + ": " + why);
  }
  // Make the rename itself durable.
  const std::string::size_type slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
  const int dfd = ::open(dir.empty() ? "/" : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

checkpoint::Checkpoint read_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open checkpoint");
  std::stringstream ss;
  ss << in.rdbuf();
  checkpoint::Checkpoint cp;
  if (!cp.ParseFromString(ss.str()))
    throw ConfigError(path + ": not a qdfleet checkpoint (protobuf decode failed)");
  if (cp.format_version() == 1)
    throw ConfigError(path + ": checkpoint format 1 was written by an earlier qdfleet whose policy "
                             "genotypes were scaled and clipped and whose hexapod had 36 genes; "
                             "this version cannot resume or read it (rerun the experiment)");
  if (cp.format_version() != kCheckpointFormat)
    throw ConfigError(path + ": checkpoint format " + std::to_string(cp.format_version()) +
                      " is not supported (expected " + std::to_string(kCheckpointFormat) + ")");
  if (!cp.has_config() || !cp.has_archive())
    throw ConfigError(path + ": checkpoint lacks its config or archive");
  return cp;
}

}  // namespace qdfleet
