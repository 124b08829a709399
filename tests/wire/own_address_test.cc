#include "common/wire/own_address.h"

#include <gtest/gtest.h>

#include <set>

namespace qdfleet {
namespace {

const char* kShared = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=4194304";

TEST(OwnAddress, IsAMulticastGroupAndPortOfItsOwnPerKey) {
  const std::string a = own_address(kShared, "QD/worker/w1");
  EXPECT_TRUE(valid_own_address(a)) << a;
  EXPECT_EQ(a, own_address(kShared, "QD/worker/w1"));  // every process derives the same
  EXPECT_EQ(a.rfind("239.255.", 0), 0u);
  std::set<std::string> groups, ports;
  for (int i = 0; i < 32; ++i) {
    const std::string x = own_address(kShared, "QD/worker/w" + std::to_string(i));
    ASSERT_TRUE(valid_own_address(x)) << x;
    groups.insert(x.substr(0, x.find(':')));
    const int port = std::stoi(x.substr(x.find(':') + 1));
    EXPECT_GT(port, 7667);
    EXPECT_LE(port, 7667 + 1024);
    ports.insert(x.substr(x.find(':') + 1));
    // Never the shared group's range: 239.255.128.0/17.
    EXPECT_GE(std::stoi(x.substr(8, x.find('.', 8) - 8)), 128) << x;
  }
  EXPECT_GE(groups.size(), 30u);  // hash collisions are rare
  EXPECT_GE(ports.size(), 30u);
}

TEST(OwnAddress, NoneOffUdpmAndPortsStayInRange) {
  EXPECT_EQ(own_address("memq://", "QD/worker/w1"), "");
  EXPECT_EQ(own_address("file:///tmp/x.log", "QD/worker/w1"), "");
  const std::string high = own_address("udpm://239.255.76.67:65535", "k");
  ASSERT_TRUE(valid_own_address(high)) << high;
  EXPECT_LT(std::stoi(high.substr(high.find(':') + 1)), 65535);
  // A URL without a port is LCM's 7667.
  EXPECT_EQ(own_address("udpm://239.255.76.67", "k"), own_address("udpm://239.255.76.67:7667", "k"));
}

TEST(OwnAddress, OnlyMulticastGroupsWithAPortAreValid) {
  for (const char* ok : {"239.255.130.4:8000", "224.0.0.251:1", "239.0.0.0:65535"}) EXPECT_TRUE(valid_own_address(ok)) << ok;
  for (const char* bad : {"", "239.255.130.4", "239.255.130.4:", "239.255.130.4:0", "239.255.130.4:65536",
                          "10.0.0.1:8000", "127.0.0.1:7667", "240.0.0.1:8000", "239.255.130:8000",
                          "239.255.130.4.5:8000", "239.255.300.4:8000", "239.255.130.4x:8000",
                          "239.255.130.4:80a", "239.255.130.4:-1", "host:8000"})
    EXPECT_FALSE(valid_own_address(bad)) << bad;
}

TEST(OwnAddress, UrlKeepsTheSharedUrlsOptions) {
  EXPECT_EQ(url_at(kShared, "239.255.130.4:8000"), "udpm://239.255.130.4:8000?ttl=1&recv_buf_size=4194304");
  EXPECT_EQ(url_at("udpm://239.255.76.67:7667", "239.255.130.4:8000"), "udpm://239.255.130.4:8000");
  EXPECT_EQ(url_at(kShared, "10.0.0.1:8000"), "");
  EXPECT_EQ(url_at("memq://", "239.255.130.4:8000"), "");
}

}  // namespace
}  // namespace qdfleet
