#include "worker/master_watch.h"

#include <utility>

namespace qdfleet {

MasterWatch::MasterWatch(std::string prefix, double no_master_warning_s, bool quiet)
    : prefix_(std::move(prefix)), no_master_warning_s_(no_master_warning_s) {
  warnings_.set_quiet(quiet);
}

MasterWatch::Heard MasterWatch::on_status(const qdwire::master_status_t& status) {
  const auto now = Clock::now();
  last_status_ = now;
  Heard heard;
  if (!status.done) {
    // Two runs on one prefix: both masters hand this worker units.
    if (status.run_id != last_run_id_ && last_run_id_ != 0 &&
        std::chrono::duration<double>(now - last_run_seen_).count() < 3.0)
      warnings_.set("two-masters", "two masters (runs " + std::to_string(last_run_id_) + " and " +
                                       std::to_string(status.run_id) + ") publish on prefix " + prefix_ +
                                       ": give one its own channel_prefix");
    last_run_id_ = status.run_id;
    last_run_seen_ = now;
    status_run_id_ = status.run_id;
    status_epoch_ = status.epoch;
  }
  if (status.run_id != announced_run_id_ && !status.done) {
    // A master we have not talked to yet (new or restarted).
    announced_run_id_ = status.run_id;
    heard.new_run = true;
  }
  // Only a completed run sends the workers home: an interrupted one will be resumed.
  if (status.state == qdwire::master_status_t::STATE_COMPLETED && status.run_id != done_run_id_) {
    done_run_id_ = status.run_id;
    heard.completed = true;
  }
  return heard;
}

void MasterWatch::update(uint64_t auth_rejected, const std::string& last_rejected_channel) {
  const auto now = Clock::now();
  const double silent = std::chrono::duration<double>(now - last_status_).count();
  if (silent > no_master_warning_s_) {
    std::string others;
    for (const auto& [prefix, seen] : other_prefixes_)
      if (std::chrono::duration<double>(now - seen).count() < silent)
        others += (others.empty() ? "" : ", ") + prefix;
    warnings_.set("no-master", "no master heard on prefix " + prefix_ + " for " +
                                   std::to_string(static_cast<int>(silent)) + " s" +
                                   (others.empty() ? "" : " (masters heard on prefix " + others +
                                                              ": see --prefix)"));
  } else {
    warnings_.clear("no-master");
  }
  if (auth_rejected > auth_rejected_)
    warnings_.set("hmac", "dropped " + std::to_string(auth_rejected) +
                              " messages without a valid HMAC tag (the last on " + last_rejected_channel +
                              "): does the master use this worker's --key-file?");
  else
    warnings_.clear("hmac");
  auth_rejected_ = auth_rejected;
  if (std::chrono::duration<double>(now - last_run_seen_).count() > 3.0) warnings_.clear("two-masters");
  if (silent < 1.0) warnings_.clear("signed");
}

}  // namespace qdfleet
