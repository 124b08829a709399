// qd-top: a terminal view of a running fleet, refreshed once a second: master progress,
// every worker, rejected messages by reason, bus counters. Listens only; publishes nothing.
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <csignal>
#include <functional>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <memory>

#include "common/cli.h"
#include "common/config_error.h"
#include "common/wire/message_auth.h"
#include "common/wire/transport.h"
#include "master/tools/fleet_view.h"

using namespace qdfleet;

namespace {

// Feeds every event of an LCM log file to the view; returns the last event's time.
int64_t replay_log(const std::string& path, const std::string& prefix, FleetView& view) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw ConfigError(path + ": cannot open LCM log file");
  int64_t last = 0;
  const std::string head = prefix + "/";
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel.compare(0, head.size(), head) != 0) continue;
    view.on_message(ev->channel, static_cast<const uint8_t*>(ev->data), static_cast<size_t>(ev->datalen),
                    ev->timestamp);
    last = std::max(last, ev->timestamp);
  }
  return last;
}

struct Screen {
  bool clear = false;  // a terminal: redraw in place
  void show(const std::string& frame) {
    if (clear) std::cout << "\033[H\033[2J" << frame << std::flush;
    else std::cout << frame << "\n" << std::flush;  // one frame after another, blank line between
  }
};

int qd_top(int argc, char** argv) {
  CommandLine cli("qd-top", "[--lcm-url URL] [--prefix PREFIX] [options]",
                  "Shows a fleet's progress, refreshed every --interval seconds: master generation,\n"
                  "evaluations, eval/s, coverage, QD score, ETA; each worker's host, pid, threads,\n"
                  "eval/s, in-flight units and last heartbeat; rejected messages by reason.\n"
                  "Only listens. On a terminal the frame is redrawn in place (quit with Ctrl-C);\n"
                  "otherwise frames follow one another, separated by a blank line.\n"
                  "With --log FILE it reads an lcm-logger recording instead and prints the frame\n"
                  "as of the recording's end.",
                  {{"lcm-url", "URL", "LCM URL of the fleet (default $LCM_DEFAULT_URL)"},
                   {"prefix", "PREFIX", "channel prefix of the experiment (default QD)"},
                   {"interval", "SECONDS", "refresh period (default 1)"},
                   {"frames", "N", "exit after N frames (default 0: until Ctrl-C)"},
                   {"exit-on-done", "", "exit after the first frame that shows the run done"},
                   {"key-file", "FILE", "the fleet's HMAC key: drop messages without a valid tag"},
                   {"log", "FILE", "render from an LCM log file instead of the network"},
                   {"plain", "", "never redraw in place, even on a terminal"}});
  if (!cli.parse(argc, argv)) return 0;
  if (!cli.positionals().empty()) throw ConfigError("unexpected argument '" + cli.positionals()[0] + "'");
  const std::string prefix = cli.get("prefix", "QD");
  if (prefix.empty()) throw ConfigError("--prefix must not be empty");
  const double interval = cli.get_double("interval", 1.0, 0.05, 3600);
  const long frames = cli.get_int("frames", 0, 0, 1000000000);
  FleetView view(prefix);

  if (cli.has("log")) {
    const int64_t end = replay_log(cli.get("log"), prefix, view);
    std::cout << view.render(end);
    return 0;
  }

  Screen screen;
  screen.clear = !cli.has("plain") && isatty(STDOUT_FILENO);
  boost::asio::io_context io;
  LcmBus bus(io, cli.get("lcm-url", ""));
  if (cli.has("key-file"))
    bus.set_auth(std::make_shared<const MessageAuth>(MessageAuth::from_file(cli.get("key-file"))));
  bus.subscribe(prefix + "/.*", [&](const std::string& channel, const uint8_t* data, size_t size) {
    view.on_message(channel, data, size, utime_now());
  });
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) io.stop();
  });
  boost::asio::steady_timer timer(io);
  long shown = 0;
  const auto period = std::chrono::microseconds(static_cast<int64_t>(interval * 1e6));
  auto next = std::chrono::steady_clock::now() + period;
  std::function<void(const boost::system::error_code&)> tick = [&](const boost::system::error_code& ec) {
    if (ec) return;
    screen.show(view.render(utime_now()));
    ++shown;
    const bool done = cli.has("exit-on-done") && view.run_done();
    if ((frames > 0 && shown >= frames) || done) {
      signals.cancel();
      io.stop();
      return;
    }
    next += period;
    timer.expires_at(next);
    timer.async_wait(tick);
  };
  timer.expires_at(next);
  timer.async_wait(tick);
  bus.start();
  io.run();
  bus.stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run_cli("qd-top", qd_top, argc, argv); }
