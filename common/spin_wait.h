// Hand-offs between the threads of one process without a sleep in between: a thread that
// waits for work polls for a short while before it sleeps, because waking a sleeping thread
// costs tens of microseconds, as much as a whole unit of a cheap task. While it polls it
// yields its core to any other runnable thread.
#pragma once

#include <algorithm>
#include <atomic>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <thread>

namespace qdfleet {

// Returns once `counter` differs from `seen`, or after `spin_us` microseconds.
inline void spin_until_changed(const std::atomic<uint64_t>& counter, uint64_t seen, int spin_us) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(spin_us);
  while (counter.load(std::memory_order_acquire) == seen) {
    std::this_thread::yield();
    if (std::chrono::steady_clock::now() >= until) return;
  }
}

// How an io thread runs its io_context.
struct IoLoop {
  // After its last handler (or idle work) it polls for this long before it blocks.
  int spin_us = 0;
  // Work it does whenever no handler is ready; returns whether it found any.
  std::function<bool()> idle_work;
};

// io.run(), with `loop`'s polling and idle work (without either: io.run() itself).
inline void run_io(boost::asio::io_context& io, const IoLoop& loop) {
  if (loop.spin_us <= 0 && !loop.idle_work) {
    io.run();
    return;
  }
  const auto spin = std::chrono::microseconds(std::max(0, loop.spin_us));
  auto until = std::chrono::steady_clock::now() + spin;
  while (!io.stopped()) {
    if (io.poll() > 0 || (loop.idle_work && loop.idle_work())) {
      until = std::chrono::steady_clock::now() + spin;
    } else if (std::chrono::steady_clock::now() < until) {
      std::this_thread::yield();
    } else {
      if (io.run_one() == 0) return;  // blocks until a handler ran
      until = std::chrono::steady_clock::now() + spin;
    }
  }
}

}  // namespace qdfleet
