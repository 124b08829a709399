// qd-inject: a rogue publisher for the fault-injection tests. It listens to STATUS and
// HEARTBEAT to learn the run id, epoch and worker ids, then publishes malformed and
// malicious messages on every channel for a bounded time:
//   results for unknown units, for another run or epoch, with wrong sizes or NaN;
//   work units with garbage task configs, negative counts and inconsistent sizes;
//   heartbeats of a fake worker; random bytes; truncated and oversized messages.
// With --forge it instead sends well-formed NaN results for the live unit ids (1..N),
// which only an HMAC key (that the injector does not have) can keep out. On udpm, every
// other message (--to-master: every one) goes to the master's own address, where the
// workers send their answers.
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cmath>
#include <deque>
#include <iostream>
#include <set>

#include "common/cli.h"
#include "common/rng.h"
#include "common/wire/own_address.h"
#include "common/wire/transport.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/parent_genotypes_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

using namespace qdfleet;

namespace {

qdwire::eval_result_t result(int64_t run, int32_t epoch, int64_t unit, int count, int dd, double f) {
  qdwire::eval_result_t r;
  r.utime = utime_now();
  r.run_id = run;
  r.epoch = epoch;
  r.unit_id = unit;
  r.worker_id = "rogue";
  r.status = 0;
  r.count = count;
  r.descriptor_dim = dd;
  r.fitness.assign(count, f);
  r.n_descriptor_values = count * dd;
  r.descriptors.assign(static_cast<size_t>(count) * dd, 0.5);
  r.valid.assign(count, 1);
  r.eval_seconds = 0.001;
  r.n_steps = 0;
  r.trajectory_chunks = 0;
  return r;
}

int qd_inject(int argc, char** argv) {
  CommandLine cli("qd-inject", "--lcm-url URL [options]", "Publishes hostile messages (tests only).",
                  {{"lcm-url", "URL", "LCM URL of the fleet"},
                   {"prefix", "PREFIX", "channel prefix (default QD)"},
                   {"seconds", "S", "how long to keep injecting (default 3)"},
                   {"rate", "N", "messages per second (default 2000)"},
                   {"forge", "", "send well-formed NaN results for unit ids 1..20000"},
                   {"to-master", "", "send everything but work units to the master's own address (udpm)"},
                   {"descriptor-dim", "D", "descriptor size of the fleet's task (default 2)"},
                   {"seed", "N", "random seed (default 1)"}});
  if (!cli.parse(argc, argv)) return 0;
  const Channels ch(cli.get("prefix", "QD"));
  const double seconds = cli.get_double("seconds", 3, 0.1, 600);
  const double rate = cli.get_double("rate", 2000, 1, 1e6);
  const bool forge = cli.has("forge");
  const bool only_to_master = cli.has("to-master");
  const int descriptor_dim = static_cast<int>(cli.get_int("descriptor-dim", 2, 1, 64));
  Rng rng(derive_key(static_cast<uint64_t>(cli.get_int("seed", 1, 0, 1L << 40)), 0x1713));

  boost::asio::io_context io;
  LcmBus bus(io, cli.get("lcm-url", ""));
  // The master's own address (common/wire/own_address.h), when the fleet is on udpm.
  const std::string master_address = own_address(bus.url(), ch.prefix + "/master");
  std::unique_ptr<LcmBus> to_master;
  if (!master_address.empty()) to_master = bus.open_like(url_at(bus.url(), master_address), LcmBus::Mode::kSendOnly);
  if (only_to_master && !to_master) {
    std::cerr << "qd-inject: --to-master needs a udpm URL\n";
    return 2;
  }
  int64_t run_id = 0;
  int32_t epoch = 0;
  std::set<std::string> workers;
  bus.subscribe(ch.status(), [&](const std::string&, const uint8_t* d, size_t n) {
    qdwire::master_status_t s;
    // With message authentication on, a 32-byte tag follows the message: skip it.
    if (decode_exact(d, n, s) || (n > 32 && decode_exact(d, n - 32, s))) {
      run_id = s.run_id;
      epoch = s.epoch;
    }
  });
  bus.subscribe(ch.heartbeat(), [&](const std::string&, const uint8_t* d, size_t n) {
    qdwire::worker_heartbeat_t h;
    if ((decode_exact(d, n, h) || (n > 32 && decode_exact(d, n - 32, h))) && h.worker_id != "rogue")
      workers.insert(h.worker_id);
  });
  // Units the master hands out (their ids and sizes), so that forged results can name a
  // live unit: the genuine result must still win it.
  std::deque<std::pair<int64_t, int32_t>> live_units;
  // And the elites they name as parents, so that forged announcements can name real ones.
  std::deque<int64_t> live_elites;
  int32_t live_dim = 100;  // their genotypes' size, once heard
  bus.subscribe(ch.prefix + "/WORK/.*", [&](const std::string&, const uint8_t* d, size_t n) {
    qdwire::eval_batch_t u;
    if (!decode_exact(d, n, u) || u.run_id != run_id) return;
    live_units.emplace_back(u.unit_id, u.count);
    if (live_units.size() > 64) live_units.pop_front();
    for (int64_t e : u.parent_elite) live_elites.push_back(e);
    while (live_elites.size() > 256) live_elites.pop_front();
    live_dim = u.genotype_dim;
  });
  // The master's own announcements name them too (units go to the workers' own addresses,
  // which this tool does not hear).
  bus.subscribe(ch.parents(), [&](const std::string&, const uint8_t* d, size_t n) {
    qdwire::parent_genotypes_t p;
    if (!decode_exact(d, n, p) || p.run_id != run_id) return;
    for (int64_t e : p.elite) live_elites.push_back(e);
    for (int64_t e : p.recipe_elite) live_elites.push_back(e);
    while (live_elites.size() > 256) live_elites.pop_front();
    live_dim = p.genotype_dim;
  });
  bus.start();

  uint64_t sent = 0;
  int64_t forged_unit = 1;
  auto random_bytes = [&](size_t n) {
    std::vector<uint8_t> b(n);
    for (auto& x : b) x = static_cast<uint8_t>(rng.next_u64());
    return b;
  };
  auto hostile = [&]() {
    uint64_t kind = rng.index(forge ? 1 : 16);
    if ((kind == 12 || kind == 13) && live_units.empty()) kind = 0;
    std::vector<uint8_t> bytes;
    std::string channel = ch.result();
    if (forge) {
      bytes = encode_message(result(run_id, epoch, forged_unit, 1, 2, NAN));
      forged_unit = forged_unit % 20000 + 1;
    } else {
      switch (kind) {
        case 0: bytes = encode_message(result(run_id, epoch, 1000000000 + static_cast<int64_t>(rng.index(1000)), 4, 2, 0.0)); break;
        case 1: bytes = encode_message(result(run_id + 1, epoch, 1, 4, 2, 0.0)); break;
        case 2: bytes = encode_message(result(run_id, epoch + 7, 1, 4, 2, 0.0)); break;
        case 3: bytes = encode_message(result(run_id, epoch, 1 + static_cast<int64_t>(rng.index(5000)), 3, 5, 0.0)); break;  // wrong sizes
        case 4: bytes = encode_message(result(run_id, epoch, 900000000, 2, 2, NAN)); break;
        case 5: {  // truncated valid result
          bytes = encode_message(result(run_id, epoch, 1, 4, 2, 0.0));
          bytes.resize(rng.index(bytes.size()));
          break;
        }
        case 6: {  // oversized: a valid result with trailing bytes
          bytes = encode_message(result(run_id, epoch, 1, 4, 2, 0.0));
          const auto extra = random_bytes(1 + rng.index(64));
          bytes.insert(bytes.end(), extra.begin(), extra.end());
          break;
        }
        case 7: {  // random bytes on any channel
          const std::string all[] = {ch.request(), ch.heartbeat(), ch.result(), ch.status(), ch.work("w1")};
          channel = all[rng.index(5)];
          bytes = random_bytes(rng.index(2000));
          break;
        }
        case 8: {  // hostile work units to real workers
          if (workers.empty()) return;
          auto it = workers.begin();
          std::advance(it, static_cast<long>(rng.index(workers.size())));
          channel = ch.work(*it);
          qdwire::eval_batch_t u{};
          u.run_id = 42;
          u.unit_id = 1;
          u.worker_seq = 1;
          u.trajectory_chunk_rows = static_cast<int32_t>(rng.index(3)) - 1;  // -1 is malformed
          const auto garbage = random_bytes(rng.index(40));
          u.task_config.assign(garbage.begin(), garbage.end());
          u.task_config_size = static_cast<int32_t>(u.task_config.size());
          u.count = static_cast<int32_t>(rng.index(3));
          u.genotype_dim = static_cast<int32_t>(rng.index(3));
          u.n_bases = static_cast<int32_t>(rng.index(2));
          u.n_base_values = u.n_bases * u.genotype_dim;
          u.bases.assign(u.n_base_values, NAN);
          u.base_index.assign(u.count, static_cast<int16_t>(rng.index(3)) - 1);
          u.noise_scale.assign(u.count, rng.index(2) ? NAN : 1e30f);
          u.noise_key.assign(u.count, 7);
          u.episode_seeds.assign(u.count, 1);
          u.n_exploration = rng.index(2) ? u.count : 0;
          u.exploration.assign(u.n_exploration, rng.index(2) ? NAN : -1.0f);
          u.n_parent_refs = static_cast<int32_t>(rng.index(2));  // an elite id that is no elite's
          u.parent_elite.assign(u.n_parent_refs, static_cast<int64_t>(rng.index(3)) - 1);
          u.parent_digest.assign(u.n_parent_refs, 5);
          u.n_line = rng.index(2) ? u.count : 0;
          u.partner_index.assign(u.n_line, static_cast<int16_t>(rng.index(4)) - 2);
          u.line_scale.assign(u.n_line, rng.index(2) ? NAN : 0.5f);
          u.iso_element.assign(u.n_line, 0);
          u.line_element.assign(u.n_line, 1);
          bytes = encode_message(u);
          if (rng.index(2)) bytes.resize(rng.index(bytes.size()));
          break;
        }
        case 9: {  // a fake worker that takes work and never answers
          qdwire::worker_heartbeat_t h{};
          h.worker_id = "rogue";
          h.host = "nowhere";
          h.threads = 1;
          h.free_slots = static_cast<int32_t>(rng.index(2)) ? -5 : 3;
          h.tasks = {"arm"};  // claims the task of the fault suite's runs, so that it gets units
          h.n_tasks = 1;
          channel = ch.heartbeat();
          bytes = encode_message(h);
          break;
        }
        case 10: {  // requests with absurd counters
          qdwire::work_request_t r{};
          r.worker_id = rng.index(2) ? "" : "ghost";
          r.free_slots = static_cast<int32_t>(rng.next_u64());
          r.last_seq_received = static_cast<int64_t>(rng.next_u64());
          channel = ch.request();
          bytes = encode_message(r);
          break;
        }
        case 14: {  // forged parents: wrong genotypes for real elite ids, or malformed
          qdwire::parent_genotypes_t p{};
          p.run_id = run_id;
          p.epoch = epoch;
          p.genotype_dim = static_cast<int32_t>(rng.index(2) ? live_dim : rng.index(8));
          p.count = 1 + static_cast<int32_t>(rng.index(2));
          for (int i = 0; i < p.count; ++i)
            p.elite.push_back(live_elites.empty() || rng.index(4) == 0
                                  ? static_cast<int64_t>(rng.index(3)) - 1
                                  : live_elites[rng.index(live_elites.size())]);
          p.n_values = p.count * p.genotype_dim - static_cast<int32_t>(rng.index(4) == 0);
          for (int k = 0; k < std::max(0, p.n_values); ++k)
            p.values.push_back(rng.index(50) == 0 ? NAN : static_cast<float>(rng.uniform()));
          p.n_values = static_cast<int32_t>(p.values.size());
          channel = ch.parents();
          bytes = encode_message(p);
          if (rng.index(4) == 0) bytes.resize(rng.index(bytes.size()));
          break;
        }
        case 15: {  // requests for parents: real, unknown and absurd elite ids
          qdwire::work_request_t r{};
          r.worker_id = "ghost";
          r.run_id = run_id;
          r.epoch = epoch;
          for (int i = 0; i < 64; ++i)
            r.missing_parents.push_back(live_elites.empty() || rng.index(2) ? static_cast<int64_t>(rng.next_u64())
                                                                             : live_elites[rng.index(live_elites.size())]);
          r.n_missing = static_cast<int32_t>(r.missing_parents.size());
          channel = ch.request();
          bytes = encode_message(r);
          break;
        }
        case 12: {  // a well-formed result for a live unit whose values are NaN
          const auto& [unit, count] = live_units[rng.index(live_units.size())];
          bytes = encode_message(result(run_id, epoch, unit, count, descriptor_dim, NAN));
          break;
        }
        case 13: {  // a result for a live unit with one evaluation too many
          const auto& [unit, count] = live_units[rng.index(live_units.size())];
          bytes = encode_message(result(run_id, epoch, unit, count + 1, descriptor_dim, 0.0));
          break;
        }
        default: {  // a result whose declared counts disagree with its arrays
          auto r = result(run_id, epoch, 1, 4, 2, 0.0);
          r.n_descriptor_values = 3;
          r.descriptors.resize(3);
          bytes = encode_message(r);
          break;
        }
      }
    }
    // Work units and parents are for the workers, who hear them on the shared group.
    const bool master_bound = to_master && channel.rfind(ch.work(""), 0) != 0 && channel != ch.parents() &&
                              (only_to_master || rng.index(2));
    LcmBus& out = master_bound ? *to_master : bus;
    out.publish(channel, bytes.data(), bytes.size());
    ++sent;
  };

  const auto start = std::chrono::steady_clock::now();
  boost::asio::steady_timer timer(io);
  std::function<void()> step = [&] {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (t > seconds) {
      io.stop();
      return;
    }
    if (run_id != 0) {
      const uint64_t due = static_cast<uint64_t>(t * rate);
      while (sent < due) hostile();
    }
    timer.expires_after(std::chrono::milliseconds(2));
    timer.async_wait([&](const boost::system::error_code& ec) {
      if (!ec) step();
    });
  };
  step();
  io.run();
  std::cout << "qd-inject: sent " << sent << " hostile messages (run " << run_id << ")\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run_cli("qd-inject", qd_inject, argc, argv); }
