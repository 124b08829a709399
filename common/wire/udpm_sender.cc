#include "common/wire/udpm_sender.h"

#include <algorithm>
#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include "common/wire/own_address.h"

namespace qdfleet {

namespace {

constexpr uint32_t kMagicShort = 0x4c433032;  // "LC02"
constexpr uint32_t kMagicLong = 0x4c433033;   // "LC03"

struct ShortHeader {
  uint32_t magic;
  uint32_t sequence;
};
struct LongHeader {
  uint32_t magic;
  uint32_t sequence;
  uint32_t message_size;  // payload bytes, the channel name not included
  uint32_t fragment_offset;
  uint16_t fragment;
  uint16_t fragments;
};
static_assert(sizeof(ShortHeader) == 8 && sizeof(LongHeader) == 20, "LCM's header layouts");

}  // namespace

UdpmSender::UdpmSender(const std::string& url) {
  UdpmEndpoint endpoint;
  if (!parse_udpm_endpoint(url, endpoint)) throw std::runtime_error("not a udpm URL with a multicast group: '" + url + "'");
  destination_.sin_family = AF_INET;
  destination_.sin_port = htons(static_cast<uint16_t>(endpoint.port));
  if (inet_pton(AF_INET, endpoint.group.c_str(), &destination_.sin_addr) != 1)
    throw std::runtime_error("not a multicast group: '" + endpoint.group + "'");
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(std::string("cannot open a UDP socket: ") + std::strerror(errno));
  const unsigned char ttl = static_cast<unsigned char>(endpoint.ttl);
  const unsigned char loop = 1;  // as LCM: processes on this host hear it too
  if (::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)) != 0 ||
      ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop)) != 0) {
    const std::string error = std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error("cannot set up multicast sending to '" + url + "': " + error);
  }
}

UdpmSender::~UdpmSender() {
  if (fd_ >= 0) ::close(fd_);
}

bool UdpmSender::send(const void* header, size_t header_size, const std::string* channel, const uint8_t* data,
                      size_t size) {
  iovec parts[3];
  int n = 0;
  parts[n++] = {const_cast<void*>(header), header_size};
  if (channel != nullptr) parts[n++] = {const_cast<char*>(channel->c_str()), channel->size() + 1};
  parts[n++] = {const_cast<uint8_t*>(data), size};
  msghdr message{};
  message.msg_name = &destination_;
  message.msg_namelen = sizeof(destination_);
  message.msg_iov = parts;
  message.msg_iovlen = static_cast<size_t>(n);
  size_t total = 0;
  for (int i = 0; i < n; ++i) total += parts[i].iov_len;
  return ::sendmsg(fd_, &message, 0) == static_cast<ssize_t>(total);
}

bool UdpmSender::publish(const std::string& channel, const uint8_t* data, size_t size) {
  if (channel.size() > kMaxChannelLength) return false;
  const size_t payload = channel.size() + 1 + size;
  std::lock_guard<std::mutex> lock(mutex_);
  const uint32_t sequence = sequence_++;
  if (payload <= kShortMessageMax) {
    const ShortHeader header{htonl(kMagicShort), htonl(sequence)};
    return send(&header, sizeof(header), &channel, data, size);
  }
  const size_t fragments = (payload + kFragmentPayloadMax - 1) / kFragmentPayloadMax;
  if (fragments > 65535 || size > UINT32_MAX) return false;
  LongHeader header{htonl(kMagicLong), htonl(sequence), htonl(static_cast<uint32_t>(size)), 0, 0,
                    htons(static_cast<uint16_t>(fragments))};
  // The first fragment carries the channel name before its data.
  size_t offset = kFragmentPayloadMax - (channel.size() + 1);
  if (!send(&header, sizeof(header), &channel, data, offset)) return false;
  for (size_t f = 1; f < fragments; ++f) {
    const size_t length = std::min(kFragmentPayloadMax, size - offset);
    header.fragment_offset = htonl(static_cast<uint32_t>(offset));
    header.fragment = htons(static_cast<uint16_t>(f));
    if (!send(&header, sizeof(header), nullptr, data + offset, length)) return false;
    offset += length;
  }
  return true;
}

}  // namespace qdfleet
