// The test-only fault injector does what its rates say: the protocol tests that rely on it
// (faults_duplicate_reorder) would prove nothing if it dropped, doubled or reordered less.
#include "common/wire/fault_injection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "common/config_error.h"

namespace qdfleet {
namespace {

// Publishes messages 0..n-1 through an injector with `spec`; returns what reached the wire.
std::vector<int> through(const std::string& spec, int n) {
  FaultInjector f(parse_fault_rates(spec));
  std::vector<int> sent;
  const FaultInjector::Send send = [&](const std::string&, const uint8_t* d, size_t) {
    sent.push_back(d[0] | (d[1] << 8));
  };
  for (int i = 0; i < n; ++i) {
    const uint8_t m[2] = {static_cast<uint8_t>(i & 0xff), static_cast<uint8_t>(i >> 8)};
    f.publish("QD/TEST", m, 2, send);
  }
  f.flush(send);
  return sent;
}

TEST(FaultInjection, RatesAreWhatTheSpecSays) {
  const int n = 20000;
  EXPECT_EQ(through("", n).size(), static_cast<size_t>(n));
  const double kept = static_cast<double>(through("drop=0.3,seed=4", n).size()) / n;
  EXPECT_NEAR(kept, 0.7, 0.02);
  const double copies = static_cast<double>(through("duplicate=0.2,seed=5", n).size()) / n;
  EXPECT_NEAR(copies, 1.2, 0.02);
  // Reordering keeps every message; a message is held back with probability `reorder`
  // unless the one before it was (it is then sent after its successor), so p / (1 + p) of
  // them come one place late.
  const std::vector<int> r = through("reorder=0.25,seed=6", n);
  ASSERT_EQ(r.size(), static_cast<size_t>(n));
  int out_of_order = 0;
  for (size_t i = 1; i < r.size(); ++i) out_of_order += r[i] < r[i - 1];
  EXPECT_NEAR(static_cast<double>(out_of_order) / n, 0.25 / 1.25, 0.02);
  std::vector<int> sorted = r;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < n; ++i) ASSERT_EQ(sorted[i], i);
  // The same seed gives the same faults.
  EXPECT_EQ(through("drop=0.3,duplicate=0.1,reorder=0.1,seed=9", 500),
            through("drop=0.3,duplicate=0.1,reorder=0.1,seed=9", 500));
}

TEST(FaultInjection, BadSpecsAreConfigErrors) {
  EXPECT_THROW(parse_fault_rates("drop=2"), ConfigError);
  EXPECT_THROW(parse_fault_rates("loss=0.1"), ConfigError);
  EXPECT_THROW(parse_fault_rates("drop"), ConfigError);
  EXPECT_NO_THROW(parse_fault_rates("drop=0.1,delay_ms=5,seed=3"));
}

}  // namespace
}  // namespace qdfleet
