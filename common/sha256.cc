#include "common/sha256.h"

#include <openssl/evp.h>

#include <stdexcept>

namespace qdfleet {

Sha256 sha256(const void* data, size_t size) {
  Sha256 out{};
  unsigned int n = 0;
  if (EVP_Digest(data, size, out.data(), &n, EVP_sha256(), nullptr) != 1 || n != out.size())
    throw std::runtime_error("SHA-256 failed");
  return out;
}

std::string hex(const Sha256& digest, size_t bytes) {
  static const char kDigits[] = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < bytes && i < digest.size(); ++i) {
    s += kDigits[digest[i] >> 4];
    s += kDigits[digest[i] & 15];
  }
  return s;
}

}  // namespace qdfleet
