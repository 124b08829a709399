// Message authentication: an HMAC-SHA256 tag over (channel, payload) appended to every
// published message, with a key shared by the master and its workers (--key-file).
// A message without a valid tag is dropped before it is decoded. Protects integrity and
// origin against anyone on the multicast group without the key; it does not encrypt, and
// anyone holding the key is trusted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace qdfleet {

class MessageAuth {
 public:
  static constexpr size_t kTagSize = 32;
  static constexpr size_t kMinKeySize = 16;

  // Throws ConfigError when the key is shorter than kMinKeySize bytes.
  explicit MessageAuth(std::string key);
  // Reads the whole file as the key (e.g. `head -c 32 /dev/urandom > fleet.key`).
  // Throws ConfigError when it cannot be read or is too short.
  static MessageAuth from_file(const std::string& path);

  // Writes kTagSize bytes to `tag`. Thread-safe.
  void sign(const std::string& channel, const uint8_t* data, size_t size, uint8_t* tag) const;
  // `size` includes the trailing tag. Constant-time comparison. Thread-safe.
  bool verify(const std::string& channel, const uint8_t* data, size_t size) const;

 private:
  std::string key_;
};

}  // namespace qdfleet
