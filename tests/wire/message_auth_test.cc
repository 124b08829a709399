// HMAC-SHA256 over (channel, payload): the tag is RFC 2104's HMAC of the 4-byte big-endian
// channel length, the channel and the payload, and verify() refuses every change.
#include "common/wire/message_auth.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "common/config_error.h"

namespace qdfleet {
namespace {

const std::string kKey = "0123456789abcdef0123456789abcdef";

std::vector<uint8_t> signed_message(const MessageAuth& auth, const std::string& channel,
                                    const std::string& payload) {
  std::vector<uint8_t> m(payload.begin(), payload.end());
  m.resize(payload.size() + MessageAuth::kTagSize);
  auth.sign(channel, m.data(), payload.size(), m.data() + payload.size());
  return m;
}

std::string hex(const uint8_t* p, size_t n) {
  std::string s;
  char b[3];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  return s;
}

// Computed apart from this code with Python's hmac module:
//   hmac.new(key, struct.pack('>I', 9) + b'QD/RESULT' + b'hello fleet', hashlib.sha256)
TEST(MessageAuth, TagIsHmacSha256OfTheLengthPrefixedChannelAndPayload) {
  const MessageAuth auth(kKey);
  const auto m = signed_message(auth, "QD/RESULT", "hello fleet");
  EXPECT_EQ(hex(m.data() + 11, MessageAuth::kTagSize),
            "cc0057f0afc78d6da6cef46818e5b84d0febe4a40163cc580e5c7a53bcb8db12");
  EXPECT_TRUE(auth.verify("QD/RESULT", m.data(), m.size()));
}

TEST(MessageAuth, RefusesAnotherKeyAnotherChannelAndEveryFlippedBit) {
  const MessageAuth auth(kKey);
  const auto m = signed_message(auth, "QD/RESULT", "hello fleet");
  EXPECT_FALSE(MessageAuth(kKey + "x").verify("QD/RESULT", m.data(), m.size()));
  EXPECT_FALSE(auth.verify("QD/STATUS", m.data(), m.size()));
  EXPECT_FALSE(auth.verify("QD/RESULTS", m.data(), m.size()));
  for (size_t i = 0; i < m.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      auto bad = m;
      bad[i] ^= static_cast<uint8_t>(1u << bit);
      ASSERT_FALSE(auth.verify("QD/RESULT", bad.data(), bad.size())) << "byte " << i << " bit " << bit;
    }
  }
  // Cut short, or nothing but a tag's worth of bytes.
  EXPECT_FALSE(auth.verify("QD/RESULT", m.data(), m.size() - 1));
  EXPECT_FALSE(auth.verify("QD/RESULT", m.data(), MessageAuth::kTagSize - 1));
  // The length prefix: moving a byte between channel and payload changes the tag.
  const auto shifted = signed_message(auth, "QD/RESULTh", "ello fleet");
  EXPECT_NE(hex(shifted.data() + 10, 32), hex(m.data() + 11, 32));
}

TEST(MessageAuth, RefusesShortKeysAndMissingKeyFiles) {
  EXPECT_THROW(MessageAuth("fifteen bytes!!"), ConfigError);
  EXPECT_NO_THROW(MessageAuth("sixteen bytes!!!"));
  try {
    MessageAuth::from_file("/nonexistent/fleet.key");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/fleet.key"), std::string::npos);
  }
}

}  // namespace
}  // namespace qdfleet
