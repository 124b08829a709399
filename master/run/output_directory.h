// The output directory of a run, made safe to share with an operator's mistakes: created if
// missing, checked to be writable, locked for the process's lifetime (a second process on the
// same directory is refused), and never silently reused. A fresh run refuses a directory
// that holds a run unless asked to start over; a resumed run accepts only the run it
// resumes (or an empty directory); re-evaluation results likewise refuse to replace
// earlier results unless asked.
#pragma once

#include <cstdint>
#include <string>

namespace qdfleet {

class OutputDirectory {
 public:
  enum class Use {
    kNewRun,   // a fresh run: no run may be there (unless overwrite)
    kResume,   // --resume: only run `run_id`'s files may be there
    kResults,  // re-evaluation results: no earlier results may be there (unless overwrite)
  };

  // mkdir -p `path`, take the lock (<path>/.lock, holding the pid) and check the contents.
  // Throws ConfigError naming the path and saying what to do: cannot be created or written,
  // in use by another process, holds a run (how to resume it, or --overwrite), holds another
  // run than the one resumed.
  OutputDirectory(std::string path, Use use, bool overwrite, int64_t run_id = 0);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int lock_fd_ = -1;
};

// mkdir -p. Throws ConfigError naming the part that cannot be created, or when `dir` exists
// and is not a directory.
void make_dirs(const std::string& dir, const std::string& option);

}  // namespace qdfleet
