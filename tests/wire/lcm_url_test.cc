// The URL a bus opens: a udpm URL that does not size its receive buffer gets one big enough
// for a fleet's bursts; everything else is left as given.
#include "common/wire/transport.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace qdfleet {
namespace {

TEST(LcmUrl, AUdpmUrlWithoutAReceiveBufferGetsTheDefault) {
  EXPECT_EQ(lcm_url_for("udpm://239.255.76.67:7667?ttl=0"),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=" + std::to_string(kDefaultReceiveBufferBytes));
  EXPECT_EQ(lcm_url_for("udpm://239.255.76.67:7667"),
            "udpm://239.255.76.67:7667?recv_buf_size=" + std::to_string(kDefaultReceiveBufferBytes));
  EXPECT_EQ(requested_receive_buffer(lcm_url_for("udpm://239.255.76.67:7667")), kDefaultReceiveBufferBytes);
}

TEST(LcmUrl, AGivenReceiveBufferAndOtherProvidersAreKept) {
  EXPECT_EQ(lcm_url_for("udpm://239.255.76.67:7667?recv_buf_size=1000&ttl=1"),
            "udpm://239.255.76.67:7667?recv_buf_size=1000&ttl=1");
  EXPECT_EQ(requested_receive_buffer("udpm://239.255.76.67:7667?ttl=1&recv_buf_size=1000"), 1000);
  EXPECT_EQ(lcm_url_for("memq://"), "memq://");
  EXPECT_EQ(lcm_url_for("file:///tmp/x.log?mode=w"), "file:///tmp/x.log?mode=w");
  EXPECT_EQ(requested_receive_buffer("memq://"), 0);
}

TEST(LcmUrl, TheDefaultUrlIsLcmsOwnWithTheBuffer) {
  const char* saved = std::getenv("LCM_DEFAULT_URL");
  const std::string keep = saved != nullptr ? saved : "";
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(lcm_url_for(""), "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=" +
                                 std::to_string(kDefaultReceiveBufferBytes));
  setenv("LCM_DEFAULT_URL", "udpm://239.255.1.2:7000?ttl=1", 1);
  EXPECT_EQ(lcm_url_for(""), "udpm://239.255.1.2:7000?ttl=1&recv_buf_size=" + std::to_string(kDefaultReceiveBufferBytes));
  if (saved != nullptr) setenv("LCM_DEFAULT_URL", keep.c_str(), 1);
  else unsetenv("LCM_DEFAULT_URL");
}

}  // namespace
}  // namespace qdfleet
