#include "deploy/embedded/qd_run.h"

#include <cstdlib>
#include <iostream>

#include "master/run/experiment_config.h"
#include "common/config_error.h"
#include "common/tasks/task_table.h"
#include "master/run/launch.h"
#include "worker/evaluators/cuda_evaluator.h"
#include "worker/evaluators/external_evaluator.h"
#include "worker/worker.h"

namespace qdfleet {
namespace {

// How long qd-run's idle threads poll for work before they sleep, for a microsecond task:
// longer than a hand-off's wake-up (33-45 us on the development machine), short enough that
// an idle run does not keep a core busy.
constexpr int kHandOffSpinUs = 300;

// The arm and the benchmark functions: analytic, microseconds a candidate, no loop that can
// hang (which only a pool thread's watchdog could report).
bool microsecond_units(const config::TaskConfig& task) {
  if (task.has_external() || task.has_plugin()) return false;
  const TaskRow* row = lookup_task(task.name());
  return row != nullptr && (row->family == TaskFamily::kArm || row->family == TaskFamily::kFunction);
}

}  // namespace

int qd_run_program(int argc, char** argv, std::string* out_dir) {
  const auto process_start = std::chrono::steady_clock::now();
  std::vector<CliOption> options = experiment_cli_options();
  options.push_back({"workers", "N", "evaluation threads (default: number of CPU cores)"});
  options.push_back({"device", "cpu|cuda", "where the worker threads evaluate (default cpu); cuda: the CUDA "
                                           "back-end, for the arm and the benchmark functions only (exit 2 "
                                           "for another task, without a CUDA device or a build with it)"});
  options.push_back({"unit-timeout", "SECONDS", "a unit still evaluating after this long means a hung task: the "
                                                "run stops with exit code 3 (default 600; 0: never)"});
  CommandLine cli("qd-run", "[CONFIG] [options]",
                  "Runs a Quality-Diversity experiment in one process: the master and N worker "
                  "threads share an in-process LCM bus.",
                  options);
  if (!cli.parse(argc, argv)) return 0;
  const long cores = std::max(1u, std::thread::hardware_concurrency());
  const int workers = static_cast<int>(cli.get_int("workers", cores, 1, 4096));
  Launch launch = load_launch(cli);
  if (print_config_requested(cli, launch.source())) return 0;
  Experiment& experiment = launch.master_experiment();
  // A task this process evaluates with a function of its embedder's (qdfleet.run): one
  // that returns the wrong shapes is bad input, said before the run touches its output.
  if (experiment.config.task().has_external()) check_external_evaluator(experiment.config.task());
  const std::string device = cli.get("device", "cpu");
  if (device == "cuda") {
    const std::string missing = cuda_kernel_missing(experiment.config.task());
    if (!missing.empty()) throw ConfigError("--device cuda: " + missing);
  }
  const bool cuda = cuda_device_option(device);
  MasterOptions mo = master_options(cli, launch, process_start);
  // The only worker shares this process's bus and hears the end at once: no repeats (a
  // fleet's master repeats its final STATUS for a second, for workers that miss one).
  mo.final_status_repeats = 0;
  if (out_dir != nullptr) *out_dir = launch.out_dir;

  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  bus.set_faults(FaultInjector::from_environment());
  apply_key_file(cli, bus);
  WorkerOptions wo;
  wo.id = "embedded";
  // A task that evaluates in microseconds and cannot hang: the master's thread is one of the
  // evaluation threads (it evaluates between its handlers) and idle threads poll before they
  // sleep, so that a unit's hand-offs cost less than its evaluations.
  const bool microsecond_task = microsecond_units(experiment.config.task());
  IoLoop loop;
  wo.io_thread_evaluates = microsecond_task;
  wo.threads = workers - (microsecond_task ? 1 : 0);
  wo.spin_us = loop.spin_us = microsecond_task ? kHandOffSpinUs : 0;
  wo.cuda = cuda;
  wo.unit_timeout_s = cli.get_double("unit-timeout", 600.0, 0.0, 1e9);
  wo.channel_prefix = experiment.config.channel_prefix();
  Worker worker(io, bus, wo);
  if (microsecond_task) loop.idle_work = [&worker] { return worker.evaluate_queued(); };
  // A hung task cannot be stopped in this process: the run ends where its last checkpoint
  // left it.
  worker.on_hung = [&](const std::string& what) {
    std::cerr << "qd-run: error: " << what << ": stopping; the run resumes from its last checkpoint in "
              << launch.out_dir << " (--continue) once the task is fixed\n"
              << std::flush;
    std::_Exit(3);
  };
  mo.local_worker_times = [&worker](LoopTimes& t) {
    t.worker_variation_s = worker.variation_seconds();
    t.worker_evaluation_s = worker.evaluation_seconds();
    t.master_evaluating_s = worker.io_thread_seconds();
  };
  Master master(io, bus, experiment, mo);
  if (!mo.quiet)
    std::cerr << "qd-run: " << launch.description() << " with " << workers
              << " worker thread(s)" << (cuda ? " on the CUDA device" : "") << ", output in " << launch.out_dir << "\n";
  bus.start();
  worker.start();
  const int code = run_master(io, master, launch, cli, loop);
  worker.stop();
  return code;
}

}  // namespace qdfleet
