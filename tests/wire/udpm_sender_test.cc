// UdpmSender against LCM's own receiver: short messages, messages at the short/fragmented
// boundary and fragmented ones arrive whole on their channels, and the sender's socket
// joins no group (LCM's own send socket does). Runs inside a private network namespace
// (tests/integration/in_netns.sh).
#include "common/wire/udpm_sender.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "common/rng.h"

namespace qdfleet {
namespace {

struct Heard {
  std::vector<std::string> channels;
  std::vector<std::vector<uint8_t>> payloads;
  void on(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    channels.push_back(channel);
    const auto* data = static_cast<const uint8_t*>(buffer->data);
    payloads.emplace_back(data, data + buffer->data_size);
  }
};

// Handles what LCM receives until `count` messages arrived or two seconds passed.
void receive(lcm::LCM& lcm, Heard& heard, size_t count) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (heard.payloads.size() < count && std::chrono::steady_clock::now() < end) lcm.handleTimeout(50);
}

std::vector<uint8_t> bytes(size_t n, uint64_t key) {
  std::vector<uint8_t> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = static_cast<uint8_t>(stream_value(key, i));
  return out;
}

// Whether /proc/net/igmp lists `group` as joined on some interface.
bool joined(const std::string& group) {
  in_addr a{};
  if (inet_pton(AF_INET, group.c_str(), &a) != 1) return false;
  char hex[9];
  std::snprintf(hex, sizeof hex, "%08X", a.s_addr);
  std::ifstream in("/proc/net/igmp");
  std::string word;
  while (in >> word)
    if (word == hex) return true;
  return false;
}

TEST(UdpmSender, LcmReceivesShortBoundaryAndFragmentedMessages) {
  const std::string url = "udpm://239.255.76.70:7670?ttl=0&recv_buf_size=4194304";
  lcm::LCM receiver(url);
  ASSERT_TRUE(receiver.good());
  Heard heard;
  receiver.subscribe("T/.*", &Heard::on, &heard);
  UdpmSender sender(url);

  const std::string channel = "T/SHORT";
  const size_t edge = UdpmSender::kShortMessageMax - channel.size() - 1;  // the largest short one
  const std::vector<std::vector<uint8_t>> sent = {
      bytes(0, 1), bytes(100, 2), bytes(edge, 3), bytes(edge + 1, 4),
      bytes(3 * UdpmSender::kFragmentPayloadMax + 17, 5)};
  for (const auto& m : sent) {
    ASSERT_TRUE(sender.publish(channel, m.data(), m.size())) << m.size();
    receive(receiver, heard, heard.payloads.size() + 1);  // one at a time: no buffer overflow
  }
  ASSERT_EQ(heard.payloads.size(), sent.size());
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(heard.channels[i], channel);
    EXPECT_EQ(heard.payloads[i], sent[i]) << "message " << i << " of " << sent[i].size() << " bytes";
  }
}

TEST(UdpmSender, RefusesWhatLcmCannotCarry) {
  UdpmSender sender("udpm://239.255.76.70:7670?ttl=0");
  const std::vector<uint8_t> m(10);
  EXPECT_FALSE(sender.publish(std::string(UdpmSender::kMaxChannelLength + 1, 'C'), m.data(), m.size()));
  EXPECT_THROW(UdpmSender("memq://"), std::runtime_error);
  EXPECT_THROW(UdpmSender("udpm://10.0.0.1:7667"), std::runtime_error);
  EXPECT_THROW(UdpmSender("udpm://239.255.76.70:7670?ttl=300"), std::runtime_error);
}

TEST(UdpmSender, JoinsNoGroupWhereLcmsSendSocketDoes) {
  const std::string group = "239.255.76.71";
  const std::string url = "udpm://" + group + ":7671?ttl=0";
  ASSERT_FALSE(joined(group));
  {
    UdpmSender sender(url);
    const uint8_t m[4] = {1, 2, 3, 4};
    ASSERT_TRUE(sender.publish("T/X", m, sizeof m));
    EXPECT_FALSE(joined(group));
  }
  lcm::LCM lcm(url);  // publishing only: LCM joins on its send socket all the same
  ASSERT_TRUE(lcm.good());
  EXPECT_TRUE(joined(group)) << "the check cannot see LCM's membership, so it proves nothing";
}

}  // namespace
}  // namespace qdfleet
