#include "common/wire/message_auth.h"

#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "common/config_error.h"

namespace qdfleet {

namespace {

struct MacDeleter {
  void operator()(EVP_MAC* m) const { EVP_MAC_free(m); }
  void operator()(EVP_MAC_CTX* c) const { EVP_MAC_CTX_free(c); }
};

// One HMAC context per thread: EVP contexts are not shareable between threads.
EVP_MAC_CTX* thread_context() {
  thread_local std::unique_ptr<EVP_MAC, MacDeleter> mac(EVP_MAC_fetch(nullptr, "HMAC", nullptr));
  thread_local std::unique_ptr<EVP_MAC_CTX, MacDeleter> ctx(mac ? EVP_MAC_CTX_new(mac.get()) : nullptr);
  if (!ctx) throw std::runtime_error("OpenSSL: HMAC is not available");
  return ctx.get();
}

}  // namespace

MessageAuth::MessageAuth(std::string key) : key_(std::move(key)) {
  if (key_.size() < kMinKeySize)
    throw ConfigError("key must be at least " + std::to_string(kMinKeySize) + " bytes, got " +
                      std::to_string(key_.size()));
}

MessageAuth MessageAuth::from_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError("--key-file " + path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return MessageAuth(ss.str());
  } catch (const ConfigError& e) {
    throw ConfigError("--key-file " + path + ": " + e.what());
  }
}

void MessageAuth::sign(const std::string& channel, const uint8_t* data, size_t size,
                       uint8_t* tag) const {
  EVP_MAC_CTX* ctx = thread_context();
  char digest[] = "SHA256";
  OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_DIGEST, digest, 0),
                         OSSL_PARAM_construct_end()};
  // The channel is length-prefixed so that (channel, payload) pairs cannot collide.
  const uint8_t len[4] = {static_cast<uint8_t>(channel.size() >> 24),
                          static_cast<uint8_t>(channel.size() >> 16),
                          static_cast<uint8_t>(channel.size() >> 8),
                          static_cast<uint8_t>(channel.size())};
  size_t out = 0;
  if (EVP_MAC_init(ctx, reinterpret_cast<const unsigned char*>(key_.data()), key_.size(), params) != 1 ||
      EVP_MAC_update(ctx, len, sizeof len) != 1 ||
      EVP_MAC_update(ctx, reinterpret_cast<const unsigned char*>(channel.data()), channel.size()) != 1 ||
      EVP_MAC_update(ctx, data, size) != 1 || EVP_MAC_final(ctx, tag, &out, kTagSize) != 1 ||
      out != kTagSize)
    throw std::runtime_error("OpenSSL: HMAC-SHA256 failed");
}

bool MessageAuth::verify(const std::string& channel, const uint8_t* data, size_t size) const {
  if (size < kTagSize) return false;
  uint8_t expected[kTagSize];
  sign(channel, data, size - kTagSize, expected);
  return CRYPTO_memcmp(expected, data + size - kTagSize, kTagSize) == 0;
}

}  // namespace qdfleet
