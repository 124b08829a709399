// SHA-256 (OpenSSL's), for checksums of files that must be whole and for digests that must
// tell different contents apart.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace qdfleet {

using Sha256 = std::array<uint8_t, 32>;

Sha256 sha256(const void* data, size_t size);
inline Sha256 sha256(const std::string& bytes) { return sha256(bytes.data(), bytes.size()); }
// Lower-case hex of the first `bytes` bytes.
std::string hex(const Sha256& digest, size_t bytes = 32);

}  // namespace qdfleet
