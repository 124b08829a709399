#include "master/run/run_outputs.h"

#include <utility>

#include "master/run/checkpoint.h"

namespace qdfleet {

bool RunOutputs::write(std::optional<checkpoint::Checkpoint> snapshot,
                       const std::function<checkpoint::Checkpoint()>& now_state, uint64_t generation, double now) {
  std::string error;
  if (!reporter_.write_metrics()) {
    error = reporter_.metrics_error();
  } else if (checkpoint_wanted()) {
    // Only after metrics.csv holds every row up to this generation: a resumed run keeps the
    // rows up to its checkpoint and must find them all.
    if (!snapshot) snapshot = now_state();
    try {
      write_checkpoint(std::move(*snapshot), out_dir_ + "/checkpoint.pb");
      checkpoint_due_ = false;
      checkpoint_generation_ = generation;
    } catch (const OutputError& e) {
      error = e.what();
    }
  }
  ActiveWarnings& w = reporter_.warnings();
  if (error.empty()) {
    error_.clear();
    w.clear("output");
    return true;
  }
  if (error_.empty()) failing_since_ = now;
  error_ = error;
  w.set("output", error + " (retrying; the run stops if this lasts " + std::to_string(static_cast<int>(retry_s_)) +
                      " s)");
  return false;
}

std::string RunOutputs::failure(uint64_t generation) const {
  return error_ + "; the run stopped at generation " + std::to_string(generation) +
         (checkpoint_generation_ > 0 ? " and its checkpoint holds generation " + std::to_string(checkpoint_generation_)
                                     : " before its first checkpoint");
}

}  // namespace qdfleet
