#include "common/wire/own_address.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>

#include "common/rng.h"

namespace qdfleet {

namespace {

constexpr int kDefaultPort = 7667;  // LCM's, when a udpm URL names none
constexpr int kPorts = 1024;

// FNV-1a, then SplitMix64's finaliser: FNV alone barely moves its high bits when only the
// last characters differ (w1, w2, ...).
uint64_t hash_of(const std::string& s) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  return mix64(h);
}

// A number of 1 to max_digits digits; false otherwise.
bool parse_digits(const std::string& p, size_t max_digits, int& value) {
  if (p.empty() || p.size() > max_digits || p.find_first_not_of("0123456789") != std::string::npos) return false;
  value = std::stoi(p);
  return true;
}
bool parse_port(const std::string& p, int& port) { return parse_digits(p, 5, port); }

// The group and port of a udpm URL ("udpm://A.B.C.D:PORT?options"); false otherwise.
bool parse_udpm(const std::string& url, std::string& group, int& port, std::string& options) {
  const std::string scheme = "udpm://";
  if (url.rfind(scheme, 0) != 0) return false;
  const size_t q = url.find('?', scheme.size());
  const std::string host_port = url.substr(scheme.size(), q == std::string::npos ? std::string::npos : q - scheme.size());
  options = q == std::string::npos ? "" : url.substr(q);
  const size_t colon = host_port.find(':');
  group = host_port.substr(0, colon);
  port = kDefaultPort;
  return colon == std::string::npos || parse_port(host_port.substr(colon + 1), port);
}

bool multicast_group(const std::string& group) {
  unsigned a, b, c, d;
  char tail;
  if (std::sscanf(group.c_str(), "%3u.%3u.%3u.%3u%c", &a, &b, &c, &d, &tail) != 4) return false;
  return a >= 224 && a <= 239 && b < 256 && c < 256 && d < 256;
}

}  // namespace

std::string own_address(const std::string& shared_url, const std::string& key) {
  std::string group, options;
  int port = 0;
  if (!parse_udpm(shared_url, group, port, options)) return "";
  const uint64_t h = hash_of(key);
  const int offset = 1 + static_cast<int>((h >> 15) % kPorts);
  const int own_port = port + offset <= 65535 ? port + offset : port - offset;
  return "239.255." + std::to_string(128 + (h & 127)) + "." + std::to_string((h >> 7) & 255) + ":" +
         std::to_string(own_port);
}

bool valid_own_address(const std::string& address) {
  const size_t colon = address.find(':');
  if (colon == std::string::npos || address.size() > 21) return false;
  int port = 0;
  return parse_port(address.substr(colon + 1), port) && port >= 1 && port <= 65535 &&
         multicast_group(address.substr(0, colon));
}

bool parse_udpm_endpoint(const std::string& url, UdpmEndpoint& out) {
  std::string options;
  if (!parse_udpm(url, out.group, out.port, options) || !multicast_group(out.group) || out.port < 1 ||
      out.port > 65535)
    return false;
  out.ttl = 0;
  std::string ttl;
  return !url_option(url, "ttl", ttl) || (parse_digits(ttl, 3, out.ttl) && out.ttl <= 255);
}

bool url_option(const std::string& url, const std::string& key, std::string& value) {
  const size_t q = url.find('?');
  if (q == std::string::npos) return false;
  const std::string prefix = key + "=";
  for (size_t at = q + 1; at < url.size();) {
    const size_t end = std::min(url.find('&', at), url.size());
    if (url.compare(at, prefix.size(), prefix) == 0) {
      value = url.substr(at + prefix.size(), end - at - prefix.size());
      return true;
    }
    at = end + 1;
  }
  return false;
}

std::string url_at(const std::string& shared_url, const std::string& address) {
  std::string group, options;
  int port = 0;
  if (!valid_own_address(address) || !parse_udpm(shared_url, group, port, options)) return "";
  return "udpm://" + address + options;
}

}  // namespace qdfleet
