// qd-log: reads an LCM log file (lcm-logger's format) with the fleet's own decoders and
// summarises it: per channel the wire type, message count, rate, bytes and how many
// decoded; optionally one line per master STATUS.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <regex>
#include <string>

#include "common/cli.h"
#include "common/config_error.h"
#include "master/tools/fleet_view.h"
#include "master/tools/wire_catalog.h"

using namespace qdfleet;

namespace {

struct ChannelStats {
  WireType type = WireType::kUnknown;
  bool mixed = false;
  uint64_t messages = 0, bytes = 0, exact = 0, tagged = 0;
  int64_t first_us = 0, last_us = 0;
};

std::string utc(int64_t us) {
  const std::time_t t = static_cast<std::time_t>(us / 1000000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

int qd_log(int argc, char** argv) {
  CommandLine cli("qd-log", "LOGFILE [--channel REGEX] [--status] [--strict]",
                  "Summarises an LCM log file, e.g. one recorded with\n"
                  "  lcm-logger --lcm-url URL -c 'QD/.*' run.lcmlog\n"
                  "decoding every message with the fleet's wire types (messages signed with\n"
                  "--key-file carry a 32-byte HMAC tag, which is accepted but not verified):\n"
                  "per channel the type, count, rate, bytes and decoded messages.",
                  {{"channel", "REGEX", "only channels matching REGEX (whole name, as LCM does)"},
                   {"status", "", "also print one line per master_status_t message"},
                   {"strict", "", "exit with code 2 when a message does not decode"}});
  if (!cli.parse(argc, argv)) return 0;
  if (cli.positionals().size() != 1) throw ConfigError("expected one LOGFILE (see qd-log --help)");
  const std::string path = cli.positionals()[0];
  std::regex filter;
  try {
    filter = std::regex(cli.get("channel", ".*"), std::regex::extended);
  } catch (const std::regex_error& e) {
    throw ConfigError("--channel: bad regular expression: " + std::string(e.what()));
  }

  lcm::LogFile log(path, "r");
  if (!log.good()) throw ConfigError(path + ": cannot open LCM log file");
  std::map<std::string, ChannelStats> channels;
  uint64_t events = 0, bytes = 0, skipped = 0;
  int64_t first = 0, last = 0;
  const bool print_status = cli.has("status");
  if (print_status)
    std::printf("%-12s %10s %12s %9s %12s %12s %8s %s\n", "T_S", "GENERATION", "EVALUATIONS", "EVAL/S",
                "COVERAGE_%", "QD_SCORE", "WORKERS", "DONE");
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (!std::regex_match(ev->channel, filter)) {
      ++skipped;
      continue;
    }
    const auto* data = static_cast<const uint8_t*>(ev->data);
    const size_t size = static_cast<size_t>(std::max<int32_t>(0, ev->datalen));
    if (events == 0) first = ev->timestamp;
    ++events;
    bytes += size;
    last = std::max(last, ev->timestamp);
    ChannelStats& c = channels[ev->channel];
    if (c.messages == 0) c.first_us = ev->timestamp;
    c.last_us = ev->timestamp;
    ++c.messages;
    c.bytes += size;
    WireType type;
    const Decoded d = decode_any(data, size, &type);
    if (c.messages == 1) c.type = type;
    else if (type != c.type) c.mixed = true;
    if (d == Decoded::kExact) ++c.exact;
    if (d == Decoded::kTagged) ++c.tagged;
    if (print_status && type == WireType::kMasterStatus && d != Decoded::kNo) {
      qdwire::master_status_t s;
      decode_lenient(data, size, s);
      std::printf("%-12.3f %10lld %12lld %9.0f %12.4f %12.6g %8d %s\n", (ev->timestamp - first) * 1e-6,
                  static_cast<long long>(s.generation), static_cast<long long>(s.evaluations), s.eval_per_s,
                  s.coverage, s.qd_score, s.workers_alive, s.done ? "yes" : "no");
    }
  }
  const double duration = events > 1 ? (last - first) * 1e-6 : 0.0;
  if (print_status) std::printf("\n");
  std::printf("log: %s\n", path.c_str());
  if (events == 0) {
    std::printf("events: 0%s\n", skipped ? " matching --channel" : "");
  } else {
    std::printf("events: %llu in %.3f s from %s, %s bytes\n", static_cast<unsigned long long>(events), duration,
                utc(first).c_str(), group_thousands(static_cast<long long>(bytes)).c_str());
  }
  if (skipped) std::printf("skipped: %llu (other channels)\n", static_cast<unsigned long long>(skipped));
  size_t wide = 7;
  for (const auto& entry : channels) wide = std::max(wide, entry.first.size());
  std::printf("%-*s  %-18s %9s %9s %13s %9s\n", static_cast<int>(wide), "CHANNEL", "TYPE", "MESSAGES", "RATE/S",
              "BYTES", "DECODED");
  uint64_t decoded = 0, tagged = 0;
  for (const auto& [name, c] : channels) {
    const double r = duration > 0 ? c.messages / duration : 0.0;
    std::printf("%-*s  %-18s %9llu %9.1f %13s %9llu\n", static_cast<int>(wide), name.c_str(),
                c.mixed ? "(mixed)" : wire_type_name(c.type), static_cast<unsigned long long>(c.messages), r,
                group_thousands(static_cast<long long>(c.bytes)).c_str(),
                static_cast<unsigned long long>(c.exact + c.tagged));
    decoded += c.exact + c.tagged;
    tagged += c.tagged;
  }
  const uint64_t undecoded = events - decoded;
  std::printf("decoded: %llu of %llu (%llu with HMAC tag)\nundecoded: %llu\n",
              static_cast<unsigned long long>(decoded), static_cast<unsigned long long>(events),
              static_cast<unsigned long long>(tagged), static_cast<unsigned long long>(undecoded));
  if (cli.has("strict") && undecoded > 0)
    throw ConfigError(path + ": " + std::to_string(undecoded) + " message(s) do not decode");
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run_cli("qd-log", qd_log, argc, argv); }
