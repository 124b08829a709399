// The whole master/worker loop in one process over memq://, as qd-run runs it, for tests.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "common/spin_wait.h"
#include "master/run/checkpoint.h"
#include "master/run/master.h"
#include "worker/worker.h"

namespace qdfleet {

struct InProcessRun {
  checkpoint::Checkpoint checkpoint;  // the final one; empty when write_files is false
  RunSummary summary;
  int exit_code = -1;
};

// How the worker's threads hand units over (qd-run's choices for a microsecond task: the
// master's thread evaluates too, idle threads poll before they sleep).
struct HandOffs {
  bool master_thread_evaluates = false;
  int spin_us = 0;
};

// Runs `e` to its end with one worker of `threads` pool threads. With write_files the master
// writes its checkpoint and metrics into a temporary directory, read back and removed.
inline InProcessRun run_in_process(Experiment& e, int threads, bool write_files = true, HandOffs hand_offs = {}) {
  std::string dir;
  if (write_files) {
    char tmpl[] = "/tmp/qdfleet-test-XXXXXX";
    dir = mkdtemp(tmpl);
  }
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  WorkerOptions wo;
  wo.id = "w";
  wo.threads = threads;
  wo.quiet = true;
  wo.channel_prefix = e.config.channel_prefix();
  wo.io_thread_evaluates = hand_offs.master_thread_evaluates;
  wo.spin_us = hand_offs.spin_us;
  Worker worker(io, bus, wo);
  IoLoop loop;
  loop.spin_us = hand_offs.spin_us;
  if (hand_offs.master_thread_evaluates) loop.idle_work = [&worker] { return worker.evaluate_queued(); };
  MasterOptions mo;
  mo.out_dir = dir;
  mo.quiet = true;
  mo.final_status_repeats = 0;  // nobody listens for the end here
  Master master(io, bus, e, mo);
  InProcessRun r;
  master.on_finished = [&](int code) {
    r.exit_code = code;
    io.stop();
  };
  bus.start();
  worker.start();
  master.start();
  run_io(io, loop);
  worker.stop();
  r.summary = master.summary();
  if (write_files) {
    r.checkpoint = read_checkpoint(dir + "/checkpoint.pb");
    std::filesystem::remove_all(dir);
  }
  return r;
}

}  // namespace qdfleet
