#include "common/wire/transport.h"

#include <algorithm>
#include <boost/asio/post.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "common/wire/own_address.h"

namespace qdfleet {

struct LcmBus::Subscription {
  LcmBus* bus;
  Handler handler;
  bool names_only = false;  // the channel name is all the handler gets: no authentication
  void on_message(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    // Exceptions must not unwind through LCM's C code.
    try {
      const auto* data = static_cast<const uint8_t*>(rbuf->data);
      size_t size = rbuf->data_size;
      if (names_only) {
        handler(channel, nullptr, 0);
        return;
      }
      if (bus->auth_) {
        if (!bus->auth_->verify(channel, data, size)) {
          ++bus->auth_rejected_;
          bus->last_auth_rejected_channel_ = channel;
          return;
        }
        size -= MessageAuth::kTagSize;
      }
      handler(channel, data, size);
    } catch (...) {
      if (!bus->pending_) bus->pending_ = std::current_exception();
    }
  }
};

std::string lcm_url_for(const std::string& url) {
  std::string u = url;
  if (u.empty()) {
    const char* env = std::getenv("LCM_DEFAULT_URL");
    u = env != nullptr && *env != '\0' ? env : "udpm://239.255.76.67:7667?ttl=0";
  }
  if (u.rfind("udpm://", 0) != 0 || requested_receive_buffer(u) > 0) return u;
  return u + (u.find('?') == std::string::npos ? "?" : "&") +
         "recv_buf_size=" + std::to_string(kDefaultReceiveBufferBytes);
}

int64_t requested_receive_buffer(const std::string& url) {
  std::string value;
  if (url.rfind("udpm://", 0) != 0 || !url_option(url, "recv_buf_size", value)) return 0;
  return std::atoll(value.c_str());
}

namespace {

// The kernel caps SO_RCVBUF at net.core.rmem_max: say so rather than drop bursts quietly.
void warn_if_receive_buffer_capped(const std::string& url) {
  const int64_t wanted = requested_receive_buffer(url);
  if (wanted <= 0) return;
  std::ifstream in("/proc/sys/net/core/rmem_max");
  int64_t max = 0;
  if (!(in >> max) || max >= wanted) return;
  std::fprintf(stderr,
               "warning: net.core.rmem_max is %lld bytes, below the %lld the LCM URL asks for: the "
               "kernel caps the receive buffer and bursts of messages will be dropped and re-sent "
               "(as root: sysctl -w net.core.rmem_max=%lld)\n",
               static_cast<long long>(max), static_cast<long long>(wanted), static_cast<long long>(wanted));
}

}  // namespace

LcmBus::LcmBus(boost::asio::io_context& io, const std::string& url, int queue_capacity, Mode mode)
    : io_(io),
      url_(lcm_url_for(url)),
      queue_capacity_(queue_capacity),
      mode_(mode),
      fd_(io),
      safety_timer_(io),
      memq_(url_.rfind("memq://", 0) == 0) {
  if (mode_ == Mode::kSendOnly && url_.rfind("udpm://", 0) == 0) {
    sender_ = std::make_unique<UdpmSender>(url_);
    return;
  }
  lcm_ = std::make_unique<lcm::LCM>(url_);
  if (!lcm_->good())
    throw std::runtime_error("cannot open LCM URL '" + url_ +
                             "' (for udpm, is there a multicast route? see deploy/README.md)");
  if (mode_ == Mode::kSendOnly) return;
  // The descriptor is LCM's receive socket: asking for it joins the group.
  const int fd = lcm_->getFileno();
  if (fd < 0) throw std::runtime_error("cannot receive on LCM URL '" + url_ + "'");
  fd_.assign(fd);
  warn_if_receive_buffer_capped(url_);
}

std::unique_ptr<LcmBus> LcmBus::open_like(const std::string& url, Mode mode) const {
  auto bus = std::make_unique<LcmBus>(io_, url, queue_capacity_, mode);
  bus->set_auth(auth_);
  if (faults_) bus->set_faults(FaultInjector::from_environment());
  if (running_) bus->start();
  return bus;
}

LcmBus::~LcmBus() {
  stop();
  // The descriptor belongs to LCM: release it instead of letting Asio close it.
  fd_.release();
}

void LcmBus::subscribe_channel_names(const std::string& channel,
                                     std::function<void(const std::string& channel)> handler) {
  subscribe(channel, [handler = std::move(handler)](const std::string& c, const uint8_t*, size_t) {
    handler(c);
  });
  if (!local()) subscriptions_.back()->names_only = true;  // the local bus checks no tags
}

void LcmBus::set_faults(std::unique_ptr<FaultInjector> faults) {
  // A memq bus without faults delivers by itself, with faults through LCM: one or the other
  // from the first subscription on.
  if (faults && memq_ && subscribed_) throw std::logic_error("LcmBus: faults must be set before subscribing");
  faults_ = std::move(faults);
}

void LcmBus::add_local(const std::string& channel, std::shared_ptr<LocalSubscription> sub) {
  sub->channel = std::regex(channel, std::regex::extended);  // as LCM matches channels
  std::lock_guard<std::mutex> lock(local_mutex_);
  local_subscriptions_.push_back(std::move(sub));
  local_routes_.clear();
  subscribed_ = true;
}

LcmBus::LocalSubscriptions LcmBus::local_route(const std::string& channel) {
  std::lock_guard<std::mutex> lock(local_mutex_);
  const auto known = local_routes_.find(channel);
  if (known != local_routes_.end()) return known->second;
  LocalSubscriptions route;
  for (const auto& sub : local_subscriptions_)
    if (std::regex_match(channel, sub->channel)) route.push_back(sub);
  // Channels are few (a prefix's fixed names and one per worker), so the cache stays small.
  return local_routes_.emplace(channel, std::move(route)).first->second;
}

void LcmBus::post_bytes(const std::string& channel, const LocalSubscriptions& subs,
                        std::shared_ptr<const std::vector<uint8_t>> bytes) {
  for (const auto& sub : subs)
    post_local([sub, bytes, channel] { sub->take_bytes(channel, bytes->data(), bytes->size()); });
}

void LcmBus::subscribe(const std::string& channel, Handler handler) {
  if (mode_ == Mode::kSendOnly) throw std::logic_error("LcmBus: a send-only bus cannot subscribe");
  subscribed_ = true;
  if (local()) {
    auto sub = std::make_shared<LocalSubscription>();
    sub->take_bytes = std::move(handler);
    add_local(channel, std::move(sub));
    return;
  }
  auto sub = std::make_unique<Subscription>();
  sub->bus = this;
  sub->handler = std::move(handler);
  lcm::Subscription* s = lcm_->subscribe(channel, &Subscription::on_message, sub.get());
  if (s == nullptr) throw std::runtime_error("LCM subscribe failed for '" + channel + "'");
  s->setQueueCapacity(queue_capacity_);
  subscriptions_.push_back(std::move(sub));
}

bool LcmBus::publish(const std::string& channel, const void* data, size_t size) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  if (local()) {
    post_bytes(channel, local_route(channel), std::make_shared<const std::vector<uint8_t>>(bytes, bytes + size));
    return true;
  }
  if (auth_) {
    thread_local std::vector<uint8_t> signed_message;
    signed_message.resize(size + MessageAuth::kTagSize);
    std::copy(bytes, bytes + size, signed_message.begin());
    auth_->sign(channel, bytes, size, signed_message.data() + size);
    bytes = signed_message.data();
    size = signed_message.size();
  }
  if (faults_) {
    faults_->publish(channel, bytes, size,
                     [this](const std::string& c, const uint8_t* d, size_t n) { send(c, d, n); });
    return true;
  }
  return send(channel, bytes, size);
}

bool LcmBus::send(const std::string& channel, const uint8_t* data, size_t size) {
  if (sender_) return sender_->publish(channel, data, size);
  return lcm_->publish(channel, data, static_cast<unsigned int>(size)) == 0;
}

void LcmBus::start() {
  if (running_) return;
  running_ = true;
  if (mode_ == Mode::kReceive) wait_for_messages();
  tick();  // also flushes the fault injector's held messages
}

void LcmBus::tick() {
  safety_timer_.expires_after(std::chrono::milliseconds(50));
  safety_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || !running_) return;
    if (faults_)
      faults_->flush([this](const std::string& c, const uint8_t* d, size_t n) { send(c, d, n); });
    if (mode_ == Mode::kReceive) drain();
    tick();
  });
}

void LcmBus::stop() {
  if (!running_) return;
  running_ = false;
  boost::system::error_code ec;
  fd_.cancel(ec);
  safety_timer_.cancel();
}

void LcmBus::wait_for_messages() {
  fd_.async_wait(boost::asio::posix::stream_descriptor::wait_read,
                 [this](const boost::system::error_code& ec) {
                   if (ec || !running_) return;
                   drain();
                   wait_for_messages();
                 });
}

void LcmBus::drain() {
  // Drain, don't single-step: handle everything that is ready, then go back to waiting.
  while (lcm_->handleTimeout(0) > 0) {
    if (pending_) {
      std::exception_ptr e = pending_;
      pending_ = nullptr;
      std::rethrow_exception(e);
    }
  }
  if (pending_) {
    std::exception_ptr e = pending_;
    pending_ = nullptr;
    std::rethrow_exception(e);
  }
}

int64_t utime_now() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace qdfleet
