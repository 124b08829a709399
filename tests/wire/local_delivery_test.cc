// Messages between the master and its workers in one process (memq://): structs handed
// over, bytes decoded, byte subscribers still served, publishing order kept.
#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/wire/fault_injection.h"
#include "common/wire/message_auth.h"
#include "common/wire/transport.h"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {
namespace {

qdwire::work_request_t request(int free_slots) {
  qdwire::work_request_t r{};
  r.worker_id = "w1";
  r.free_slots = free_slots;
  r.n_missing = 2;
  r.missing_parents = {11, 12};
  return r;
}

bool same(const qdwire::work_request_t& a, const qdwire::work_request_t& b) {
  return encode_message(a) == encode_message(b);
}

// Runs the io_context until `done` or 5 s.
template <class Done>
void run_until(boost::asio::io_context& io, Done done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!done() && std::chrono::steady_clock::now() < end) {
    io.restart();
    io.run_for(std::chrono::milliseconds(10));
  }
}

TEST(LocalDelivery, HandsTheStructOverWithItsEncodedSize) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  std::vector<qdwire::work_request_t> got;
  std::vector<size_t> sizes;
  bus.subscribe_message<qdwire::work_request_t>("QD/REQUEST", [&](qdwire::work_request_t& r, size_t n) {
    got.push_back(r);
    sizes.push_back(n);
  });
  bus.start();
  const qdwire::work_request_t sent = request(3);
  ASSERT_TRUE(bus.publish_message("QD/REQUEST", sent));
  qdwire::work_request_t moved = request(4);
  ASSERT_TRUE(bus.publish_message("QD/REQUEST", std::move(moved)));
  EXPECT_TRUE(got.empty()) << "delivered on the io thread, not inside publish";
  run_until(io, [&] { return got.size() == 2; });
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(same(got[0], sent));
  EXPECT_TRUE(same(got[1], request(4)));
  EXPECT_EQ(sizes[0], encode_message(sent).size());
}

TEST(LocalDelivery, DecodesBytesAndReportsMalformedOnes) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  std::vector<qdwire::work_request_t> got;
  std::vector<std::vector<uint8_t>> malformed;
  bus.subscribe_message<qdwire::work_request_t>(
      "QD/REQUEST", [&](qdwire::work_request_t& r, size_t) { got.push_back(r); },
      [&](const uint8_t* d, size_t n) { malformed.emplace_back(d, d + n); });
  bus.start();
  const std::vector<uint8_t> good = encode_message(request(5));
  std::vector<uint8_t> truncated(good.begin(), good.end() - 3);
  bus.publish("QD/REQUEST", good.data(), good.size());
  bus.publish("QD/REQUEST", truncated.data(), truncated.size());
  // A message of another type on the channel is malformed for this handler.
  qdwire::worker_heartbeat_t hb{};
  hb.worker_id = "w1";
  const std::vector<uint8_t> other = encode_message(hb);
  bus.publish("QD/REQUEST", other.data(), other.size());
  run_until(io, [&] { return got.size() + malformed.size() == 3; });
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(same(got[0], request(5)));
  ASSERT_EQ(malformed.size(), 2u);
  EXPECT_EQ(malformed[0], truncated);
  EXPECT_EQ(malformed[1], other);
}

TEST(LocalDelivery, ByteSubscribersOfTheChannelStillGetTheEncodedMessage) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  int typed = 0;
  std::vector<std::vector<uint8_t>> bytes;
  bus.subscribe_message<qdwire::work_request_t>("QD/REQUEST", [&](qdwire::work_request_t&, size_t) { ++typed; });
  bus.subscribe("QD/REQ.*", [&](const std::string&, const uint8_t* d, size_t n) { bytes.emplace_back(d, d + n); });
  bus.start();
  const qdwire::work_request_t sent = request(6);
  bus.publish_message("QD/REQUEST", sent);
  run_until(io, [&] { return typed == 1 && bytes.size() == 1; });
  EXPECT_EQ(typed, 1) << "once, not once more through the bytes";
  ASSERT_EQ(bytes.size(), 1u);
  EXPECT_EQ(bytes[0], encode_message(sent));
}

TEST(LocalDelivery, KeepsThePublishingOrderAcrossChannelsAndTypes) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  std::vector<std::string> order;
  bus.subscribe_message<qdwire::work_request_t>(
      "QD/REQUEST", [&](qdwire::work_request_t& r, size_t) { order.push_back("r" + std::to_string(r.free_slots)); });
  bus.subscribe_message<qdwire::worker_heartbeat_t>(
      "QD/HEARTBEAT", [&](qdwire::worker_heartbeat_t& h, size_t) { order.push_back("h" + h.worker_id); });
  bus.start();
  // From another thread, as a worker's pool publishes its results.
  std::thread publisher([&] {
    for (int i = 0; i < 50; ++i) {
      bus.publish_message("QD/REQUEST", request(i));
      qdwire::worker_heartbeat_t hb{};
      hb.worker_id = std::to_string(i);
      bus.publish_message("QD/HEARTBEAT", hb);
    }
  });
  publisher.join();
  run_until(io, [&] { return order.size() == 100; });
  ASSERT_EQ(order.size(), 100u);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(order[2 * i], "r" + std::to_string(i));
    EXPECT_EQ(order[2 * i + 1], "h" + std::to_string(i));
  }
}

TEST(LocalDelivery, TypedAndByteSubscribersHearOneOrder) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  std::vector<std::string> order;
  bus.subscribe_message<qdwire::work_request_t>(
      "QD/REQUEST", [&](qdwire::work_request_t& r, size_t) { order.push_back("typed" + std::to_string(r.free_slots)); });
  bus.subscribe("QD/OTHER", [&](const std::string&, const uint8_t*, size_t n) {
    order.push_back("bytes" + std::to_string(n));
  });
  bus.start();
  const std::vector<uint8_t> one(1), two(2);
  bus.publish_message("QD/REQUEST", request(1));
  bus.publish("QD/OTHER", one.data(), one.size());
  bus.publish_message("QD/REQUEST", request(2));
  bus.publish("QD/OTHER", two.data(), two.size());
  run_until(io, [&] { return order.size() == 4; });
  EXPECT_EQ(order, (std::vector<std::string>{"typed1", "bytes1", "typed2", "bytes2"}));
}

TEST(LocalDelivery, AStoppedBusDeliversNothing) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  int got = 0;
  bus.subscribe_message<qdwire::work_request_t>("QD/REQUEST", [&](qdwire::work_request_t&, size_t) { ++got; });
  bus.start();
  bus.publish_message("QD/REQUEST", request(1));
  bus.stop();
  io.run_for(std::chrono::milliseconds(50));
  EXPECT_EQ(got, 0);
}

TEST(LocalDelivery, WithAKeyTheStructsStillArriveAndTheBytesAreSigned) {
  boost::asio::io_context io;
  LcmBus bus(io, "memq://");
  bus.set_auth(std::make_shared<MessageAuth>(std::string(32, 'k')));
  int typed = 0;
  std::vector<std::vector<uint8_t>> bytes;
  bus.subscribe_message<qdwire::work_request_t>("QD/REQUEST", [&](qdwire::work_request_t&, size_t) { ++typed; });
  bus.subscribe("QD/REQUEST", [&](const std::string&, const uint8_t* d, size_t n) { bytes.emplace_back(d, d + n); });
  bus.start();
  bus.publish_message("QD/REQUEST", request(2));
  run_until(io, [&] { return typed == 1 && bytes.size() == 1; });
  EXPECT_EQ(typed, 1);
  ASSERT_EQ(bytes.size(), 1u) << "verified and stripped of its tag for the byte subscriber";
  EXPECT_EQ(bytes[0], encode_message(request(2)));
  EXPECT_EQ(bus.auth_rejected(), 0u);
}

TEST(LocalDelivery, InjectedFaultsNeedTheEncodedPath) {
  boost::asio::io_context io;
  {
    // Faults first: the subscriptions are then LCM's, whose path the faults act on.
    LcmBus bus(io, "memq://");
    FaultRates none;
    bus.set_faults(std::make_unique<FaultInjector>(none));
    int got = 0;
    bus.subscribe_message<qdwire::work_request_t>("QD/REQUEST", [&](qdwire::work_request_t&, size_t) { ++got; });
    bus.start();
    bus.publish_message("QD/REQUEST", request(1));
    run_until(io, [&] { return got == 1; });
    EXPECT_EQ(got, 1);
  }
  LcmBus bus(io, "memq://");
  bus.subscribe("QD/STATUS", [](const std::string&, const uint8_t*, size_t) {});
  EXPECT_THROW(bus.set_faults(std::make_unique<FaultInjector>(FaultRates{})), std::logic_error);
}

}  // namespace
}  // namespace qdfleet
