#include "launch.h"

#include <sys/stat.h>

#include <boost/asio/signal_set.hpp>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <iostream>

#include "archive_plot.h"
#include "checkpoint.h"
#include "curves_plot.h"
#include "config.h"
#include "config_error.h"

namespace qdfleet {

std::vector<CliOption> experiment_cli_options() {
  return {
      {"config", "FILE", "experiment config in protobuf text format (or give it as CONFIG)"},
      {"set", "TEXT", "merge a text-format fragment into the config, e.g. "
                      "'budget { max_evaluations: 100000 }'", true},
      {"resume", "CHECKPOINT", "continue the run saved in CHECKPOINT (epoch + 1)"},
      {"out", "DIR", "output directory for metrics.csv and checkpoint.pb (default out/<name>)"},
      {"print-config", "", "print the effective config with all defaults and exit"},
      {"quiet", "", "no progress line on stderr"},
      {"no-plot", "", "do not draw archive.png at the end"},
      {"key-file", "FILE", "HMAC-SHA256 key shared with the workers: sign every message and "
                           "drop every message without a valid tag"},
  };
}

Experiment load_experiment(const CommandLine& cli) {
  const auto& pos = cli.positionals();
  if (pos.size() > 1) throw ConfigError("expected at most one CONFIG argument");
  if (!pos.empty() && cli.has("config")) throw ConfigError("give CONFIG or --config, not both");
  const std::string path = pos.empty() ? cli.get("config") : pos.front();

  config::ExperimentConfig overlay;
  int index = 0;
  for (const std::string& fragment : cli.all("set"))
    overlay_config(parse_config_text(fragment, "--set #" + std::to_string(++index)), overlay);

  if (cli.has("resume")) {
    if (!path.empty()) throw ConfigError("--resume takes its config from the checkpoint; drop CONFIG");
    return Experiment::resume(read_checkpoint(cli.get("resume")), overlay);
  }
  if (path.empty()) throw ConfigError("no config given (CONFIG, --config FILE or --resume FILE)");
  config::ExperimentConfig cfg = load_config(path);
  overlay_config(overlay, cfg);
  return Experiment::create(cfg);
}

std::string prepare_out_dir(const CommandLine& cli, const Experiment& experiment) {
  const std::string dir = cli.get("out", "out/" + experiment.config.name());
  std::string partial;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      if (!partial.empty() && ::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST)
        throw ConfigError("--out: cannot create " + partial + ": " + std::strerror(errno));
    }
    if (i < dir.size()) partial += dir[i];
  }
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw ConfigError("--out: " + dir + " is not a directory");
  return dir;
}

bool print_config_requested(const CommandLine& cli, const Experiment& experiment) {
  if (!cli.has("print-config")) return false;
  std::cout << config_to_text(experiment.config);
  return true;
}

MasterOptions master_options(const CommandLine& cli, const Experiment& experiment,
                             std::chrono::steady_clock::time_point process_start) {
  MasterOptions mo;
  mo.out_dir = prepare_out_dir(cli, experiment);
  mo.quiet = cli.has("quiet");
  mo.process_start = process_start;
  return mo;
}

void apply_key_file(const CommandLine& cli, LcmBus& bus) {
  if (cli.has("key-file"))
    bus.set_auth(std::make_shared<const MessageAuth>(MessageAuth::from_file(cli.get("key-file"))));
}

int run_master(boost::asio::io_context& io, Master& master, const Experiment& experiment,
               const CommandLine& cli, const std::string& out_dir) {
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
  io.run();
  if (!cli.has("no-plot")) {
    // Pictures are a convenience: a failure to draw is reported, never fatal.
    try {
      plot_archive(*experiment.archive, experiment.spec, experiment.config.name(),
                   out_dir + "/archive.png");
      plot_curves(out_dir + "/metrics.csv", out_dir + "/curves.png");
      if (!cli.has("quiet"))
        std::cerr << "archive: " << out_dir << "/checkpoint.pb, plots: " << out_dir
                  << "/archive.png, " << out_dir << "/curves.png\n";
    } catch (const std::exception& e) {
      std::cerr << "warning: " << e.what() << "\n";
    }
  }
  std::cout << summary_json(master.summary()) << std::endl;
  return exit_code;
}

}  // namespace qdfleet
