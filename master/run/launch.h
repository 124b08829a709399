// What qd-master and qd-run share: the command-line options that pick an experiment
// (config file, --set fragments, --resume, --reevaluate), the output directory, and the run
// loop with signal handling and the closing JSON line.
#pragma once

#include <boost/asio/io_context.hpp>
#include <memory>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/spin_wait.h"
#include "common/wire/transport.h"
#include "master/run/experiment.h"
#include "master/run/master.h"
#include "master/run/output_directory.h"
#include "master/run/reevaluation.h"

namespace qdfleet {

// The options every master-side program accepts.
std::vector<CliOption> experiment_cli_options();

// Builds the experiment from `cli`: positional CONFIG or --config, then every --set in
// order; or --resume CHECKPOINT (with --set limited to budget/scheduler/output).
// Throws ConfigError.
// --continue: the run --out holds, if it has a checkpoint. `resumed_from` is set to the
// checkpoint resumed (empty for a fresh run).
Experiment load_experiment(const CommandLine& cli, std::string* resumed_from);

// --max-memory and, unless --quiet, progress lines for long set-ups. Throws ConfigError.
SetupOptions setup_options(const CommandLine& cli);

// What a master-side program runs: an experiment (fresh or resumed), or with
// --reevaluate R --resume CHECKPOINT the re-evaluation of the checkpoint's elites.
struct Launch {
  Experiment experiment;                       // without --reevaluate
  std::unique_ptr<Reevaluation> reevaluation;  // with --reevaluate
  std::string resumed_from;                    // the checkpoint resumed, if any
  std::unique_ptr<OutputDirectory> out;        // set by master_options (holds its lock)
  std::string out_dir;                         // out->path()

  // The experiment the master runs.
  Experiment& master_experiment() { return reevaluation ? reevaluation->experiment : experiment; }
  // The experiment the user named (its config is what --print-config prints).
  const Experiment& source() const { return reevaluation ? reevaluation->original : experiment; }
  // One phrase for the start-up line: the experiment's name, or what is re-evaluated.
  std::string description() const;
};

// load_experiment, or with --reevaluate R the re-evaluation of --resume CHECKPOINT (--set
// limited to scheduler/output; budget and mode are the re-evaluation's own). Throws
// ConfigError (R < 1, no --resume, an empty archive, ...).
Launch load_launch(const CommandLine& cli);

// Prints the effective config and returns true when --print-config was given.
bool print_config_requested(const CommandLine& cli, const Experiment& experiment);

// Output directory (output_directory.h: created, locked, checked; stored in launch.out),
// --quiet, and the process start time for wall_s. A run writes to --out DIR (default
// out/<name>; resumed: the checkpoint's directory); a re-evaluation to --out DIR (default
// <checkpoint's directory>/corrected), never to the checkpoint's own directory, and its
// master writes no metrics.csv or checkpoint of its own. Throws ConfigError.
MasterOptions master_options(const CommandLine& cli, Launch& launch,
                             std::chrono::steady_clock::time_point process_start);

// --key-file FILE, if given, turns on message authentication. Throws ConfigError.
void apply_key_file(const CommandLine& cli, LcmBus& bus);

// Runs `master` on `io` until it finishes or SIGINT/SIGTERM, then draws
// <out_dir>/archive.png and <out_dir>/curves.png (unless --no-plot) and prints the summary
// JSON on stdout. A completed re-evaluation instead writes the corrected checkpoint.pb,
// elites.csv, corrected.json and archive.png to out_dir and prints the corrected-metrics
// JSON; an interrupted one writes nothing. `loop`: how this thread runs `io` (qd-run's
// master thread also evaluates). Returns the exit code.
int run_master(boost::asio::io_context& io, Master& master, Launch& launch, const CommandLine& cli,
               const IoLoop& loop = {});

}  // namespace qdfleet
