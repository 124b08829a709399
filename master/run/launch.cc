#include "master/run/launch.h"

#include <sys/stat.h>
#include <unistd.h>

#include <boost/asio/signal_set.hpp>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <thread>

#include "common/config_error.h"
#include "master/plot/archive_plot.h"
#include "common/clock.h"
#include "common/durable_file.h"
#include "common/progress.h"
#include "common/tasks/task_plugin.h"
#include "master/plot/curves_plot.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "master/run/memory_estimate.h"
#include "master/run/output_directory.h"

namespace qdfleet {

std::vector<CliOption> experiment_cli_options() {
  return {
      {"config", "FILE", "experiment config in protobuf text format (or give it as CONFIG)"},
      {"set", "TEXT", "merge a text-format fragment into the config, e.g. "
                      "'budget { max_evaluations: 100000 }'", true},
      {"resume", "CHECKPOINT", "continue the run saved in CHECKPOINT (epoch + 1)"},
      {"out", "DIR", "output directory for metrics.csv and checkpoint.pb (default out/<name>, or "
                     "with --resume the checkpoint's directory); a directory holding another run "
                     "is refused"},
      {"overwrite", "", "start a new run in --out even if it holds one (its files are replaced)"},
      {"continue", "", "resume the run --out holds, if it holds one (as --resume DIR/checkpoint.pb, "
                       "CONFIG checked against it), else start CONFIG: the command to repeat after "
                       "a stop"},
      {"resume-corrected", "", "allow --resume of a corrected archive (the output of --reevaluate): "
                               "the run goes on from the re-evaluated elites"},
      {"max-memory", "BYTES", "refuse a config whose estimated memory exceeds BYTES, e.g. 8G "
                              "(default: this machine's memory)"},
      {"cvt-cache", "DIR", "keep CVT centroids in DIR, one file per set of inputs that determines "
                           "them, and reuse them: a repeated experiment skips k-means (default: none)"},
      {"plugin", "LIB", "load the task plugin LIB (a shared library implementing qdfleet/task.h): "
                        "its task can then be named in the config; give the workers the same LIB", true},
      {"print-config", "", "print the effective config with all defaults and exit"},
      {"quiet", "", "no progress line on stderr"},
      {"no-plot", "", "do not draw archive.png at the end"},
      {"key-file", "FILE", "HMAC-SHA256 key shared with the workers: sign every message and "
                           "drop every message without a valid tag"},
      {"reevaluate", "R", "corrected metrics: evaluate every elite of --resume CHECKPOINT R "
                          "times and write the archive of medians to --out DIR (default "
                          "<checkpoint's directory>/corrected)"},
  };
}

namespace {

std::string parent_dir(const std::string& path) {
  const std::string::size_type slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

// The corrected results' directory: --out DIR or <checkpoint's directory>/corrected;
// never the directory of the checkpoint (or of another link to it), whose checkpoint.pb and
// metrics.csv belong to the original run.
std::unique_ptr<OutputDirectory> corrected_dir(const CommandLine& cli, const Reevaluation& r) {
  const std::string source_dir = parent_dir(r.checkpoint_path);
  const std::string dir = cli.get("out", source_dir == "/" ? "/corrected" : source_dir + "/corrected");
  if (same_file(dir, source_dir) || same_file(dir + "/checkpoint.pb", r.checkpoint_path))
    throw ConfigError("--out: " + dir + " holds the checkpoint being re-evaluated; the corrected "
                      "archive must not overwrite the original run's files (give another --out)");
  return std::make_unique<OutputDirectory>(dir, OutputDirectory::Use::kResults, cli.has("overwrite"));
}

// The run's directory: --out DIR, by default the resumed checkpoint's directory or
// out/<experiment name>.
std::unique_ptr<OutputDirectory> run_dir(const CommandLine& cli, const Launch& launch) {
  const Experiment& e = launch.experiment;
  if (!launch.resumed_from.empty()) {
    if (cli.has("overwrite")) throw ConfigError("--overwrite starts a new run; it cannot resume one");
    return std::make_unique<OutputDirectory>(cli.get("out", parent_dir(launch.resumed_from)),
                                             OutputDirectory::Use::kResume, false, e.run_id);
  }
  return std::make_unique<OutputDirectory>(cli.get("out", "out/" + e.config.name()),
                                           OutputDirectory::Use::kNewRun, cli.has("overwrite"));
}

// Writes the corrected results of a completed re-evaluation, then prints its JSON line.
void finish_reevaluation(const Reevaluation& r, const ReevaluationReport& report,
                         const std::string& json, const CommandLine& cli, const std::string& dir) {
  write_checkpoint(corrected_checkpoint(r), dir + "/checkpoint.pb");
  write_corrected_elites_csv(r, dir + "/elites.csv");
  write_file_atomically(dir + "/corrected.json", json + "\n");
  const bool plot = !cli.has("no-plot");
  if (plot) {
    try {
      plot_archive(*r.experiment.archive, r.experiment.spec,
                   r.original.config.name() + " corrected (median of " +
                       std::to_string(report.repeats) + ")",
                   dir + "/archive.png");
    } catch (const std::exception& e) {
      std::cerr << "warning: " << e.what() << "\n";
    }
  }
  if (!cli.has("quiet")) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "corrected: coverage %.2f%% -> %.2f%% | qd %.6g -> %.6g | max %.6g -> %.6g | "
                  "archive loss %.2f%%\n",
                  report.original.coverage, report.corrected.coverage, report.original.qd_score,
                  report.corrected.qd_score, report.original.max_fitness,
                  report.corrected.max_fitness, report.archive_loss_percent);
    std::cerr << buf << "corrected archive: " << dir << "/checkpoint.pb, per elite: " << dir
              << "/elites.csv" << (plot ? ", plot: " + dir + "/archive.png" : "") << "\n";
  }
}

}  // namespace

SetupOptions setup_options(const CommandLine& cli) {
  SetupOptions s;
  if (cli.has("max-memory")) s.memory_limit = parse_bytes(cli.get("max-memory"), "--max-memory");
  if (cli.has("cvt-cache")) {
    s.cvt_cache_dir = cli.get("cvt-cache");
    if (s.cvt_cache_dir.empty()) throw ConfigError("--cvt-cache: expected a directory");
  }
  s.warning = [](const std::string& text) { std::cerr << "warning: " << text << "\n"; };
  if (!cli.has("quiet")) {
    // Quick set-ups say nothing; long ones a line every few seconds.
    const auto start = std::chrono::steady_clock::now();
    s.progress = [start, last = 0.0](const std::string& phase) mutable {
      const double t = seconds_since(start);
      if (t < 1.0 || t - last < 3.0) return;
      last = t;
      std::cerr << "set-up " << format_duration(t) << ": " << phase << std::endl;
    };
  }
  return s;
}

std::string Launch::description() const {
  if (!reevaluation) return experiment.config.name();
  const ReevaluationEmitter& e = *reevaluation->emitter;
  return "re-evaluating the " + std::to_string(e.elites()) + " elites of " +
         reevaluation->checkpoint_path + " " + std::to_string(e.repeats()) + " times (" +
         std::to_string(static_cast<uint64_t>(e.elites()) * static_cast<uint64_t>(e.repeats())) +
         " evaluations)";
}

Launch load_launch(const CommandLine& cli) {
  load_task_plugins(cli.all("plugin"));
  Launch launch;
  if (!cli.has("reevaluate")) {
    launch.experiment = load_experiment(cli, &launch.resumed_from);
    return launch;
  }
  const int repeats = static_cast<int>(cli.get_int("reevaluate", 0, 1, kMaxReevaluations));
  if (!cli.has("resume"))
    throw ConfigError("--reevaluate R needs --resume CHECKPOINT (the archive whose elites are "
                      "re-evaluated)");
  if (!cli.positionals().empty() || cli.has("config"))
    throw ConfigError("--reevaluate takes its config from the checkpoint; drop CONFIG/--config");
  const config::ExperimentConfig overlay = set_fragments(cli.all("set"));
  if (overlay.has_budget())
    throw ConfigError("--reevaluate: the budget is elites x R evaluations; drop --set 'budget ...'");
  const std::string path = cli.get("resume");
  launch.resumed_from = path;
  checkpoint::Checkpoint source = read_checkpoint(path);
  Experiment original = Experiment::resume(source, overlay, setup_options(cli));
  launch.reevaluation = std::make_unique<Reevaluation>(
      make_reevaluation(path, std::move(source), std::move(original), repeats));
  return launch;
}

namespace {

// A corrected archive holds medians of re-evaluations, not elites the emitter found: going
// on from it is a different experiment, done only when asked for.
checkpoint::Checkpoint resume_source(const CommandLine& cli, const std::string& path) {
  checkpoint::Checkpoint cp = read_checkpoint(path);
  if (cp.corrected_repeats() > 0 && !cli.has("resume-corrected"))
    throw ConfigError(path + " is a corrected archive (medians of " +
                      std::to_string(cp.corrected_repeats()) +
                      " re-evaluations per elite), not a run's checkpoint: resume the original "
                      "run's checkpoint, or give --resume-corrected to go on from the corrected elites");
  return cp;
}

}  // namespace

Experiment load_experiment(const CommandLine& cli, std::string* resumed_from) {
  const auto& pos = cli.positionals();
  if (pos.size() > 1) throw ConfigError("expected at most one CONFIG argument");
  if (!pos.empty() && cli.has("config")) throw ConfigError("give CONFIG or --config, not both");
  const std::string path = pos.empty() ? cli.get("config") : pos.front();

  const config::ExperimentConfig overlay = set_fragments(cli.all("set"));

  if (cli.has("resume")) {
    if (!path.empty()) throw ConfigError("--resume takes its config from the checkpoint; drop CONFIG");
    if (cli.has("continue")) throw ConfigError("give --resume CHECKPOINT or --continue, not both");
    *resumed_from = cli.get("resume");
    return Experiment::resume(resume_source(cli, *resumed_from), overlay, setup_options(cli));
  }
  if (path.empty()) throw ConfigError("no config given (CONFIG, --config FILE or --resume FILE)");
  config::ExperimentConfig cfg = load_config(path);
  overlay_config(overlay, cfg);
  if (cli.has("continue")) {
    // The run this command started before, if it left a checkpoint: the same experiment
    // (resume refuses a CONFIG whose search differs), budget and scheduler as given now.
    const std::string checkpoint = cli.get("out", "out/" + cfg.name()) + "/checkpoint.pb";
    if (::access(checkpoint.c_str(), F_OK) == 0) {
      *resumed_from = checkpoint;
      return Experiment::resume(resume_source(cli, checkpoint), cfg, setup_options(cli));
    }
  }
  return Experiment::create(cfg, setup_options(cli));
}

bool print_config_requested(const CommandLine& cli, const Experiment& experiment) {
  if (!cli.has("print-config")) return false;
  std::cout << config_to_text(experiment.config);
  return true;
}

MasterOptions master_options(const CommandLine& cli, Launch& launch,
                             std::chrono::steady_clock::time_point process_start) {
  MasterOptions mo;
  if (launch.reevaluation) {
    // The results are written once the re-evaluation is complete; the master itself writes
    // nothing (its checkpoint would be of the re-evaluation, not of an archive).
    launch.out = corrected_dir(cli, *launch.reevaluation);
    launch.out_dir = launch.out->path();
  } else {
    launch.out = run_dir(cli, launch);
    launch.out_dir = launch.out->path();
    mo.out_dir = launch.out_dir;
  }
  mo.quiet = cli.has("quiet");
  mo.process_start = process_start;
  return mo;
}

void apply_key_file(const CommandLine& cli, LcmBus& bus) {
  if (cli.has("key-file"))
    bus.set_auth(std::make_shared<const MessageAuth>(MessageAuth::from_file(cli.get("key-file"))));
}

int run_master(boost::asio::io_context& io, Master& master, Launch& launch, const CommandLine& cli,
               const IoLoop& loop) {
  int exit_code = 1;
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int sig) {
    if (!ec) master.interrupt(sig);
  });
  master.on_finished = [&](int code) {
    exit_code = code;
    signals.cancel();
    io.stop();
  };
  master.start();
  run_io(io, loop);
  const std::string& out_dir = launch.out_dir;
  if (launch.reevaluation) {
    const RunSummary summary = master.summary();
    const ReevaluationReport report = reevaluation_report(*launch.reevaluation);
    const std::string json = reevaluation_json(report, summary);
    if (summary.completed) finish_reevaluation(*launch.reevaluation, report, json, cli, out_dir);
    else std::cerr << "re-evaluation stopped before the end: nothing written to " << out_dir << "\n";
    std::cout << json << std::endl;
    return exit_code;
  }
  const Experiment& experiment = launch.experiment;
  const RunSummary summary = master.summary();
  if (!summary.error.empty()) {
    std::cerr << cli.program() << ": error: " << summary.error << "\n" << cli.program()
              << ": once " << out_dir << " can be written again, resume with --resume " << out_dir
              << "/checkpoint.pb (or repeat the command with --continue)\n";
    std::cout << summary_json(summary) << std::endl;
    return exit_code;
  }
  if (!cli.has("no-plot")) {
    // Pictures are a convenience: a failure to draw is reported, never fatal. The two are
    // drawn at once, on separate cairo surfaces.
    std::string curves_error;
    std::thread curves([&] {
      try {
        plot_curves(out_dir + "/metrics.csv", out_dir + "/curves.png");
      } catch (const std::exception& e) {
        curves_error = e.what();
      }
    });
    std::string archive_error;
    try {
      plot_archive(*experiment.archive, experiment.spec, experiment.config.name(), out_dir + "/archive.png");
    } catch (const std::exception& e) {
      archive_error = e.what();
    }
    curves.join();
    for (const std::string& error : {archive_error, curves_error})
      if (!error.empty()) std::cerr << "warning: " << error << "\n";
    if (archive_error.empty() && curves_error.empty() && !cli.has("quiet"))
      std::cerr << "archive: " << out_dir << "/checkpoint.pb, plots: " << out_dir << "/archive.png, " << out_dir
                << "/curves.png\n";
  }
  std::cout << summary_json(summary) << std::endl;
  return exit_code;
}

}  // namespace qdfleet
