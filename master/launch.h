// What qd-master and qd-run share: the command-line options that pick an experiment
// (config file, --set fragments, --resume), the output directory, and the run loop with
// signal handling and the closing JSON line.
#pragma once

#include <boost/asio/io_context.hpp>
#include <vector>

#include "cli.h"
#include "experiment.h"
#include "master.h"
#include "transport.h"

namespace qdfleet {

// The options every master-side program accepts.
std::vector<CliOption> experiment_cli_options();

// Builds the experiment from `cli`: positional CONFIG or --config, then every --set in
// order; or --resume CHECKPOINT (with --set limited to budget/scheduler/output).
// Throws ConfigError.
Experiment load_experiment(const CommandLine& cli);

// --out DIR (default out/<experiment name>), created if missing. Throws ConfigError when it
// cannot be created.
std::string prepare_out_dir(const CommandLine& cli, const Experiment& experiment);

// Prints the effective config and returns true when --print-config was given.
bool print_config_requested(const CommandLine& cli, const Experiment& experiment);

// Output directory (created), --quiet, and the process start time for wall_s.
MasterOptions master_options(const CommandLine& cli, const Experiment& experiment,
                             std::chrono::steady_clock::time_point process_start);

// --key-file FILE, if given, turns on message authentication. Throws ConfigError.
void apply_key_file(const CommandLine& cli, LcmBus& bus);

// Runs `master` on `io` until it finishes or SIGINT/SIGTERM, then draws
// <out_dir>/archive.png and <out_dir>/curves.png (unless --no-plot) and prints the summary
// JSON on stdout. Returns the exit code.
int run_master(boost::asio::io_context& io, Master& master, const Experiment& experiment,
               const CommandLine& cli, const std::string& out_dir);

}  // namespace qdfleet
