// qd-master: the master process of a fleet of qd-worker processes.
#include <iostream>

#include "common/memory_tuning.h"
#include "master/run/experiment_config.h"
#include "master/run/launch.h"

using namespace qdfleet;

static int qd_master(int argc, char** argv) {
  const auto process_start = std::chrono::steady_clock::now();
  std::vector<CliOption> options = experiment_cli_options();
  options.push_back({"lcm-url", "URL",
                     "LCM URL shared with the workers (default $LCM_DEFAULT_URL or "
                     "udpm://239.255.76.67:7667?ttl=0)"});
  options.push_back({"shared-group-only", "",
                     "send work units on the shared group only, not to the workers' own addresses, and "
                     "have the answers come back there, not to the master's, so that lcm-logger on "
                     "the shared URL records the whole run"});
  CommandLine cli("qd-master", "[CONFIG] [options]",
                  "Runs a Quality-Diversity experiment, sending work units to qd-worker "
                  "processes over LCM and keeping the archive.",
                  options);
  if (!cli.parse(argc, argv)) return 0;
  Launch launch = load_launch(cli);
  if (print_config_requested(cli, launch.source())) return 0;
  MasterOptions mo = master_options(cli, launch, process_start);
  mo.own_addresses = !cli.has("shared-group-only");
  Experiment& experiment = launch.master_experiment();
  boost::asio::io_context io;
  LcmBus bus(io, cli.get("lcm-url", ""));
  bus.set_faults(FaultInjector::from_environment());
  apply_key_file(cli, bus);
  Master master(io, bus, experiment, mo);
  if (!mo.quiet)
    std::cerr << "qd-master: run " << master.run_id() << " epoch " << experiment.epoch
              << (launch.reevaluation ? " (" + launch.description() + ")" : std::string())
              << " on " << (bus.url().empty() ? "LCM default URL" : bus.url()) << ", output in "
              << launch.out_dir << "\n";
  bus.start();
  return run_master(io, master, launch, cli);
}

int main(int argc, char** argv) {
  qdfleet::keep_large_buffers_in_the_heap();
  return qdfleet::run_cli("qd-master", qd_master, argc, argv);
}
