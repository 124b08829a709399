// Point-to-point delivery over multicast. On one shared group every process receives every
// datagram and LCM drops what is not its own in user space, so each worker would receive
// the whole fleet's work. Instead each worker also listens on an "own address", a multicast
// group and port of its own derived from its prefix and id, and the master sends its units
// there; the master listens on one of its own ("<prefix>/master"), where the workers send
// their results and requests. Everything else (STATUS, HEARTBEAT, the learners' broadcast)
// stays on the shared group, where lcm-spy and lcm-logger see it.
//
// Both the group and the port differ: an IGMP-snooping switch forwards a group only to the
// hosts that joined it, and Linux delivers a joined group's datagrams to every socket on
// the host bound to the port (LCM binds INADDR_ANY), so on one host only the port separates.
#pragma once

#include <string>

namespace qdfleet {

// "A.B.C.D:PORT" for `key` (e.g. "QD/worker/w1"): a group in 239.255.128.0/17 and a port in
// the 1,024 above the shared URL's (below it when those would pass 65535). "" when
// `shared_url` is not udpm:// (memq has one process; nothing to separate).
std::string own_address(const std::string& shared_url, const std::string& key);

// Whether `address` is "A.B.C.D:PORT" with A.B.C.D an IPv4 multicast group (224.0.0.0/4)
// and PORT in 1..65535: what the master and the workers accept from the wire.
bool valid_own_address(const std::string& address);

// The destination of a udpm URL: its group, port (LCM's 7667 when none) and multicast TTL
// (the ttl option; LCM's 0 when none). False when `url` is not udpm:// or names no valid
// multicast group, port or TTL.
struct UdpmEndpoint {
  std::string group;
  int port = 0;
  int ttl = 0;
};
bool parse_udpm_endpoint(const std::string& url, UdpmEndpoint& out);
// The value of option `key` in a URL's query ("udpm://...?ttl=1&recv_buf_size=4194304"),
// the first if repeated; false when it has none.
bool url_option(const std::string& url, const std::string& key, std::string& value);

// `shared_url` with its group and port replaced by `address` (its options, TTL and receive
// buffer included, kept). "" when either is not valid.
std::string url_at(const std::string& shared_url, const std::string& address);

}  // namespace qdfleet
