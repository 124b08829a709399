// A run's files, metrics.csv and checkpoint.pb, as the master writes them: the queued
// metrics rows after every generation, then the checkpoint when one is due, and while the
// disk refuses either a warning and retries, the run stopping once the refusal has lasted
// output_retry_s. io thread only.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "master/run/run_reporter.h"
#include "proto/checkpoint.pb.h"

namespace qdfleet {

class RunOutputs {
 public:
  // out_dir: "" for no checkpoint (metrics.csv is the reporter's to place).
  RunOutputs(RunReporter& reporter, std::string out_dir, double retry_s)
      : reporter_(reporter), out_dir_(std::move(out_dir)), retry_s_(retry_s) {}

  // A checkpoint is due (the generation's checkpoint_every, or the run's end).
  void set_checkpoint_due() { checkpoint_due_ = true; }
  // Whether the next write holds a checkpoint.
  bool checkpoint_wanted() const { return checkpoint_due_ && !out_dir_.empty(); }
  // The generation a resumed run's checkpoint holds (on disk already).
  void resumed_at(uint64_t generation) { checkpoint_generation_ = generation; }

  // Writes the queued metrics rows, then the due checkpoint (`snapshot`, else now_state())
  // of generation `generation`. False (and a warning while it lasts) when the disk refused
  // either, which stays due. `now`: the master's clock.
  bool write(std::optional<checkpoint::Checkpoint> snapshot,
             const std::function<checkpoint::Checkpoint()>& now_state, uint64_t generation, double now);
  bool failing() const { return !error_.empty(); }
  // Whether writes have failed for as long as they may.
  bool failed_too_long(double now) const { return failing() && now - failing_since_ >= retry_s_; }
  // Why the run stopped when its last writes failed, at generation `generation`.
  std::string failure(uint64_t generation) const;

 private:
  RunReporter& reporter_;
  const std::string out_dir_;
  const double retry_s_;
  bool checkpoint_due_ = false;
  uint64_t checkpoint_generation_ = 0;  // of the last checkpoint written (or resumed from)
  std::string error_;                   // the last refused write, while writes fail
  double failing_since_ = 0;
};

}  // namespace qdfleet
