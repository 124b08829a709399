// LCM driven by a Boost.Asio io_context: the LCM file descriptor is watched with a
// posix::stream_descriptor and drained on the io thread, so message handlers, timers and
// signals all run on that one thread.
//
// The same class serves udpm:// (processes, machines) and memq:// (one process: the master
// and its embedded workers share one instance, which is what makes memq a bus). A memq bus
// without injected faults delivers every message itself, posted to the io thread in
// publishing order, and a message published with publish_message reaches the handlers of
// subscribe_message as the struct itself: nothing leaves the process, so it pays for no
// encoding, decoding, HMAC or wire guard. (With faults, memq goes through LCM like udpm.)
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdint>
#include <exception>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/wire/fault_injection.h"
#include "common/wire/message_auth.h"
#include "common/wire/udpm_sender.h"
#include "common/wire/wire_guard.h"

namespace qdfleet {

// The URL LcmBus opens for `url` ("" is LCM's default: $LCM_DEFAULT_URL, else
// udpm://239.255.76.67:7667?ttl=0): a udpm URL without recv_buf_size gets
// kDefaultReceiveBufferBytes, since the kernel's default socket buffer (about 200 KB)
// overflows in one burst of a fleet's results and every datagram lost there costs a re-send.
constexpr int kDefaultReceiveBufferBytes = 1 << 22;  // 4 MiB
std::string lcm_url_for(const std::string& url);
// The receive buffer a udpm URL asks for (0 when none or not udpm).
int64_t requested_receive_buffer(const std::string& url);

class LcmBus {
 public:
  using Handler = std::function<void(const std::string& channel, const uint8_t* data, size_t size)>;

  // Opens lcm_url_for(url). Every subscription gets a queue of `queue_capacity` messages
  // (LCM's default of 30 drops bursts). Warns on stderr when the kernel caps the receive
  // buffer below what the URL asks for (net.core.rmem_max). Throws std::runtime_error when
  // LCM cannot be initialised.
  // A kSendOnly bus only sends, to another process's own address (own_address.h):
  // subscribe() is an error. On udpm it sends through a UdpmSender, which joins no group
  // (LCM's send socket would join it, and the host's link would get what others send there).
  enum class Mode { kReceive, kSendOnly };
  LcmBus(boost::asio::io_context& io, const std::string& url, int queue_capacity = 10000,
         Mode mode = Mode::kReceive);
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  // `channel` is an LCM channel regex. Call on the io thread before or after start().
  // A handler may throw: the exception is held while LCM's C callback returns and is
  // rethrown from the io_context's run() on the io thread.
  void subscribe(const std::string& channel, Handler handler);
  // Subscribes a handler of decoded messages: handler(msg, size) gets each message on
  // `channel` that decodes as Msg (decode_exact), `size` its encoded length; malformed(data,
  // size) each one that does not (when set). On a memq bus without faults a message of type
  // Msg published with publish_message is handed over without encoding; one published as
  // bytes is decoded as on udpm. Handlers run on the io thread either way.
  template <class Msg>
  void subscribe_message(const std::string& channel, std::function<void(Msg& msg, size_t size)> handler,
                         std::function<void(const uint8_t* data, size_t size)> malformed = nullptr);
  // Hears which channels matching `channel` carry messages, never their contents: nothing
  // is authenticated or counted as rejected (e.g. other experiments' STATUS, signed with
  // other keys). Call on the io thread.
  void subscribe_channel_names(const std::string& channel,
                               std::function<void(const std::string& channel)> handler);

  // Signs every outgoing message and drops every incoming one without a valid tag.
  // Call before start().
  void set_auth(std::shared_ptr<const MessageAuth> auth) { auth_ = std::move(auth); }
  bool has_auth() const { return auth_ != nullptr; }

  // Injects faults into every publish (tests of the protocol only). Call before start()
  // and, on memq, before any subscription (faults need LCM's path).
  void set_faults(std::unique_ptr<FaultInjector> faults);

  // A bus on `url` with this one's key and, when this one injects faults, the environment's
  // faults (QDFLEET_FAULTS), started when this one is.
  std::unique_ptr<LcmBus> open_like(const std::string& url, Mode mode) const;

  // Thread-safe (LCM serialises transmission). Returns false when LCM reports a failure.
  // Goes through the fault injector, if one was set.
  bool publish(const std::string& channel, const void* data, size_t size);
  // Encodes and publishes `msg`; on memq without faults hands it to the channel's
  // subscribe_message handlers of its type instead (copied, or moved when it is an rvalue)
  // and encodes it only for the channel's other subscribers. Thread-safe.
  template <class M>
  bool publish_message(const std::string& channel, M&& msg);

  // Begins watching the descriptor on the io_context.
  void start();
  // Stops watching (pending handlers are cancelled). Idempotent.
  void stop();

  const std::string& url() const { return url_; }
  // A memq:// bus: every subscriber shares this process.
  bool in_process() const { return memq_; }
  // Incoming messages dropped for a missing or wrong HMAC tag (io thread).
  uint64_t auth_rejected() const { return auth_rejected_; }
  // The channel of the last one (who sent it: a master publishes STATUS and WORK).
  const std::string& last_auth_rejected_channel() const { return last_auth_rejected_channel_; }

 private:
  struct Subscription;
  // A subscription on a memq bus without faults, where the bus delivers every message
  // itself: posted to the io thread, in publishing order for all subscribers.
  struct LocalSubscription {
    std::regex channel;
    std::string type;  // the LCM type a subscribe_message handler takes; "" for bytes
    std::function<void(void* msg, size_t size)> take;  // msg: that type's struct
    std::function<void(const std::string& channel, const uint8_t* data, size_t size)> take_bytes;
  };
  using LocalSubscriptions = std::vector<std::shared_ptr<LocalSubscription>>;
  bool local() const { return memq_ && !faults_; }
  void add_local(const std::string& channel, std::shared_ptr<LocalSubscription> sub);
  // The local subscriptions that hear `channel`.
  LocalSubscriptions local_route(const std::string& channel);
  // Posts `bytes` to each of `subs`' take_bytes.
  void post_bytes(const std::string& channel, const LocalSubscriptions& subs,
                  std::shared_ptr<const std::vector<uint8_t>> bytes);
  // Runs `deliver` on the io thread unless the bus is stopped or gone by then.
  template <class F>
  void post_local(F deliver);
  void wait_for_messages();  // drains the socket whenever it is readable
  void tick();
  void drain();
  bool send(const std::string& channel, const uint8_t* data, size_t size);

  boost::asio::io_context& io_;
  std::string url_;
  std::unique_ptr<lcm::LCM> lcm_;      // every bus but a udpm send-only one
  std::unique_ptr<UdpmSender> sender_;  // a udpm send-only bus
  int queue_capacity_;
  Mode mode_;
  boost::asio::posix::stream_descriptor fd_;
  boost::asio::steady_timer safety_timer_;  // drains periodically in case an edge is missed
  std::vector<std::unique_ptr<Subscription>> subscriptions_;
  std::exception_ptr pending_;
  bool running_ = false;
  std::shared_ptr<const MessageAuth> auth_;
  std::unique_ptr<FaultInjector> faults_;
  uint64_t auth_rejected_ = 0;
  std::string last_auth_rejected_channel_;
  // In-process delivery (memq without faults). Publishers on any thread read the routes.
  const bool memq_;
  bool subscribed_ = false;  // faults must come first on memq
  std::mutex local_mutex_;
  LocalSubscriptions local_subscriptions_;
  std::unordered_map<std::string, LocalSubscriptions> local_routes_;  // by channel, cleared on subscribe
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);  // posted deliveries check it
};

// Decodes an LCM message and accepts it only if its declared lengths fit the bytes (see
// wire_guard.h), the fingerprint matches, and the decode consumes exactly `size` bytes
// ("decoding is validation"). Never throws.
template <class Msg>
bool decode_exact(const uint8_t* data, size_t size, Msg& out) {
  if (size > static_cast<size_t>(INT32_MAX)) return false;
  static const char* const layout = wire_layout(Msg::getTypeName());
  if (!wire_fits(layout, data, size)) return false;
  try {
    return out.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (...) {
    return false;
  }
}

// Whether `data` is a message of type Msg followed by an HMAC tag: a sender with --key-file
// heard by a receiver without one. Never throws.
template <class Msg>
bool signed_message(const uint8_t* data, size_t size, Msg& out) {
  return size > MessageAuth::kTagSize && decode_exact(data, size - MessageAuth::kTagSize, out);
}

// The LCM encoding of `msg` (fingerprint included), as it goes on the wire.
template <class Msg>
std::vector<uint8_t> encode_message(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

template <class Msg>
void LcmBus::subscribe_message(const std::string& channel, std::function<void(Msg&, size_t)> handler,
                               std::function<void(const uint8_t*, size_t)> malformed) {
  auto take_bytes = [handler, malformed](const std::string&, const uint8_t* data, size_t size) {
    Msg msg;
    if (decode_exact(data, size, msg)) {
      handler(msg, size);
    } else if (malformed) {
      malformed(data, size);
    }
  };
  if (!local()) {
    subscribe(channel, std::move(take_bytes));
    return;
  }
  auto sub = std::make_shared<LocalSubscription>();
  sub->type = Msg::getTypeName();
  sub->take = [handler](void* msg, size_t size) { handler(*static_cast<Msg*>(msg), size); };
  sub->take_bytes = std::move(take_bytes);
  add_local(channel, std::move(sub));
}

template <class F>
void LcmBus::post_local(F deliver) {
  boost::asio::post(io_, [this, alive = std::weak_ptr<bool>(alive_), deliver = std::move(deliver)]() mutable {
    if (alive.expired() || !running_) return;
    deliver();
  });
}

template <class M>
bool LcmBus::publish_message(const std::string& channel, M&& msg) {
  using Msg = std::decay_t<M>;
  if (local()) {
    const LocalSubscriptions route = local_route(channel);
    const std::string_view type = Msg::getTypeName();
    size_t last_typed = route.size();
    LocalSubscriptions others;  // byte subscribers, and handlers of another type (malformed)
    for (size_t i = 0; i < route.size(); ++i) {
      if (route[i]->type == type)
        last_typed = i;
      else
        others.push_back(route[i]);
    }
    if (!others.empty()) post_bytes(channel, others, std::make_shared<const std::vector<uint8_t>>(encode_message(msg)));
    const size_t size = static_cast<size_t>(msg.getEncodedSize());
    for (size_t i = 0; i < route.size(); ++i) {
      if (route[i]->type != type) continue;
      // The last one may take the caller's message.
      Msg copy = i == last_typed ? Msg(std::forward<M>(msg)) : Msg(msg);
      post_local([sub = route[i], copy = std::move(copy), size]() mutable { sub->take(&copy, size); });
    }
    return true;
  }
  thread_local std::vector<uint8_t> buffer;
  const int size = msg.getEncodedSize();
  if (size < 0) return false;
  buffer.resize(static_cast<size_t>(size));
  if (msg.encode(buffer.data(), 0, size) != size) return false;
  return publish(channel, buffer.data(), buffer.size());
}

// Channel names under a prefix, e.g. "QD".
struct Channels {
  explicit Channels(std::string prefix) : prefix(std::move(prefix)) {}
  std::string prefix;
  std::string request() const { return prefix + "/REQUEST"; }
  std::string heartbeat() const { return prefix + "/HEARTBEAT"; }
  std::string result() const { return prefix + "/RESULT"; }
  std::string trajectory() const { return prefix + "/TRAJECTORY"; }
  std::string status() const { return prefix + "/STATUS"; }
  std::string work(const std::string& worker_id) const { return prefix + "/WORK/" + worker_id; }
  // Policy-gradient variation on the workers: the learners' broadcast, one worker's units,
  // the results.
  std::string learner() const { return prefix + "/LEARNER"; }
  std::string variation(const std::string& worker_id) const { return prefix + "/VARIATION/" + worker_id; }
  std::string variation_result() const { return prefix + "/VARIATION_RESULT"; }
  // PBT agents trained on the workers: one host's strings and units, the answers.
  std::string agent(const std::string& worker_id) const { return prefix + "/AGENT/" + worker_id; }
  std::string train(const std::string& worker_id) const { return prefix + "/TRAIN/" + worker_id; }
  std::string train_result() const { return prefix + "/TRAIN_RESULT"; }
  // The parents work units name by elite id (proto/lcm/parent_genotypes_t.lcm).
  std::string parents() const { return prefix + "/PARENTS"; }
  // The prefix of a STATUS, REQUEST, HEARTBEAT, RESULT or TRAJECTORY channel.
  static std::string prefix_of(const std::string& channel) { return channel.substr(0, channel.rfind('/')); }
};

// Microseconds since the UNIX epoch (the LCM convention for utime fields).
int64_t utime_now();

}  // namespace qdfleet
