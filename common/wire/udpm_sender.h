// Sends LCM messages to a udpm group without joining it. LCM's own send socket joins the
// group it sends to (IP_ADD_MEMBERSHIP on its transmit socket), so an IGMP-snooping switch
// forwards that group's traffic to every host that sends there: a worker answering on the
// master's result address would receive every other worker's results too. This sender
// writes the same datagrams as LCM's udpm provider (the LCM UDP multicast protocol: "LC02"
// short messages, "LC03" fragments, the channel name after the header, a sequence number
// per sender), with the URL's TTL and multicast loopback on, from a socket that joins
// nothing, so LCM receivers, lcm-spy and lcm-logger decode them as any LCM message.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <netinet/in.h>
#include <string>

namespace qdfleet {

class UdpmSender {
 public:
  // Throws std::runtime_error when `url` is not a valid udpm URL or the socket cannot be
  // set up.
  explicit UdpmSender(const std::string& url);
  ~UdpmSender();
  UdpmSender(const UdpmSender&) = delete;
  UdpmSender& operator=(const UdpmSender&) = delete;

  // Thread-safe. False when the channel name is too long, the message too large for LCM's
  // fragment count, or the kernel refuses a datagram.
  bool publish(const std::string& channel, const uint8_t* data, size_t size);

  // LCM's limits (udpm_util.h): the largest channel name + NUL + payload sent as one
  // datagram, and the most bytes a fragment carries.
  static constexpr size_t kShortMessageMax = 65499;
  static constexpr size_t kFragmentPayloadMax = 65487;
  static constexpr size_t kMaxChannelLength = 63;

 private:
  bool send(const void* header, size_t header_size, const std::string* channel, const uint8_t* data,
            size_t size);

  int fd_ = -1;
  sockaddr_in destination_{};
  std::mutex mutex_;  // one message's fragments together, one sequence number each
  uint32_t sequence_ = 0;
};

}  // namespace qdfleet
