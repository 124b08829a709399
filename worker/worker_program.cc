#include "worker/worker_program.h"

#include <boost/asio/signal_set.hpp>
#include <csignal>
#include <iostream>

#include "common/cli.h"
#include "common/config_error.h"
#include "common/tasks/task_plugin.h"
#include "worker/evaluators/cuda_evaluator.h"
#include "worker/worker.h"

namespace qdfleet {

int qd_worker_program(int argc, char** argv) {
  CommandLine cli("qd-worker", "[options]",
                  "Evaluates work units sent by a qd-master over LCM.",
                  {
                      {"lcm-url", "URL", "LCM URL shared with the master (default $LCM_DEFAULT_URL)"},
                      {"threads", "N", "evaluation threads (default 1)"},
                      {"id", "ID", "worker id, unique on the bus (default host-pid)"},
                      {"prefix", "PREFIX", "channel prefix of the experiment (default QD)"},
                      {"heartbeat", "SECONDS", "heartbeat period (default 1)"},
                      {"exit-on-done", "", "exit when the master announces that its run completed (an interrupted master is waited for)"},
                      {"key-file", "FILE", "HMAC-SHA256 key shared with the master"},
                      {"quiet", "", "no log lines on stderr"},
                      {"shared-group-only", "", "hear work and answer on the shared group only, not on its own "
                                                "address and the master's (where a firewall admits only the "
                                                "shared group)"},
                      {"parent-cache-mb", "MB", "memory for the parent genotypes units name by reference "
                                                "(default 1024; about the archive's cells x 4 bytes a gene; a parent it lacks is asked for again)"},
                      {"agent-cache-mb", "MB", "memory for the learners and replay buffers of the PBT agents it "
                                               "trains (default 2048; an agent whose buffer was evicted has it sent whole)"},
                      {"unit-timeout", "SECONDS", "a unit still evaluating after this long means a hung task: "
                                                  "the worker exits with code 3 for its supervisor to restart it "
                                                  "(default 600; 0: never)"},
                      {"plugin", "LIB", "load the task plugin LIB (qdfleet/task.h) and serve its task too", true},
                      {"device", "cpu|cuda", "where the tasks are evaluated (default cpu); cuda: the CUDA "
                                             "back-end, for the arm and the benchmark functions only (exit 2 "
                                             "without a CUDA device or a build with it)"},
                      {"null-evaluator", "", "benchmarks only: answer every unit at once with a pseudo-result "
                                             "(a hash of the genotype) instead of running the task"},
                      {"null-recipes", "", "with --null-evaluator: the pseudo-result of each candidate's recipe "
                                           "(its parents' digests and noise positions), nothing rebuilt and no "
                                           "parent held: the master and the network alone are measured"},
                  });
  if (!cli.parse(argc, argv)) return 0;
  if (!cli.positionals().empty())
    throw qdfleet::ConfigError("unexpected argument '" + cli.positionals().front() + "'");
  load_task_plugins(cli.all("plugin"));
  WorkerOptions wo;
  wo.threads = static_cast<int>(cli.get_int("threads", 1, 1, 4096));
  wo.id = cli.get("id", default_worker_id());
  wo.channel_prefix = cli.get("prefix", "QD");
  wo.heartbeat_period_s = cli.get_double("heartbeat", 1.0, 0.05, 60.0);
  wo.exit_on_done = cli.has("exit-on-done");
  wo.quiet = cli.has("quiet");
  wo.null_evaluator = cli.has("null-evaluator");
  wo.null_recipes = cli.has("null-recipes");
  if (wo.null_recipes && !wo.null_evaluator) throw qdfleet::ConfigError("--null-recipes needs --null-evaluator");
  wo.cuda = cuda_device_option(cli.get("device", "cpu"));
  if (wo.cuda && wo.null_evaluator) throw qdfleet::ConfigError("--device cuda and --null-evaluator exclude each other");
  wo.own_address = !cli.has("shared-group-only");
  wo.unit_timeout_s = cli.get_double("unit-timeout", 600.0, 0.0, 1e9);
  wo.parent_cache_bytes = static_cast<size_t>(cli.get_int("parent-cache-mb", 1024, 1, 1 << 20)) << 20;
  wo.agent_cache_bytes = static_cast<size_t>(cli.get_int("agent-cache-mb", 2048, 1, 1 << 24)) << 20;

  boost::asio::io_context io;
  LcmBus bus(io, cli.get("lcm-url", ""));
  bus.set_faults(FaultInjector::from_environment());
  if (cli.has("key-file"))
    bus.set_auth(std::make_shared<const MessageAuth>(MessageAuth::from_file(cli.get("key-file"))));
  Worker worker(io, bus, wo);
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) io.stop();
  });
  worker.on_done = [&] {
    signals.cancel();
    io.stop();
  };
  bus.start();
  worker.start();
  if (!wo.quiet)
    std::cerr << "qd-worker " << wo.id << ": " << wo.threads << " thread(s)"
              << (wo.null_evaluator ? " with the null evaluator (pseudo-results, for benchmarks)" : "")
              << (wo.cuda ? " on the CUDA device" : "") << " on "
              << (bus.url().empty() ? "LCM default URL" : bus.url())
              << (worker.own_address().empty() ? std::string() : ", its units also on " + worker.own_address()) << "\n";
  io.run();
  worker.stop();
  if (!wo.quiet)
    std::cerr << "qd-worker " << wo.id << ": " << worker.units_done() << " units, "
              << worker.evaluations_done() << " evaluations, " << worker.work_bytes_received()
              << " work bytes received, " << worker.parent_bytes_received() << " parent bytes received, "
              << (worker.parent_cache().rebuilt() > 0
                      ? std::to_string(worker.parent_cache().rebuilt()) + " parents rebuilt from recipes, "
                      : std::string())
              << (worker.parent_requests() > 0 ? std::to_string(worker.parent_requests()) + " requests for " +
                                                     std::to_string(worker.parents_asked()) + " missing parents, "
                                               : std::string())
              << (worker.children_computed() + worker.variation_stale() > 0
                      ? std::to_string(worker.children_computed()) + " policy-gradient children (" +
                            std::to_string(worker.variation_stale()) + " variation units stale), "
                      : std::string())
              << (worker.agents_trained() + worker.train_stale() > 0
                      ? std::to_string(worker.agents_trained()) + " agents trained (" +
                            std::to_string(worker.train_stale()) + " train units stale), "
                      : std::string())
              << worker.units_rejected()
              << " malformed units rejected\n";
  return 0;
}

}  // namespace qdfleet
