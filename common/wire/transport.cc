#include "common/wire/transport.h"

#include <algorithm>
#include <boost/asio/post.hpp>
#include <chrono>
#include <stdexcept>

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

LcmBus::LcmBus(boost::asio::io_context& io, const std::string& url, int queue_capacity)
    : io_(io),
      url_(url),
      lcm_(url),
      queue_capacity_(queue_capacity),
      fd_(io),
      safety_timer_(io) {
  if (!lcm_.good())
    throw std::runtime_error("cannot open LCM URL '" + url +
                             "' (for udpm, is there a multicast route? see deploy/README.md)");
  fd_.assign(lcm_.getFileno());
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
  subscriptions_.back()->names_only = true;
}

void LcmBus::subscribe(const std::string& channel, Handler handler) {
  auto sub = std::make_unique<Subscription>();
  sub->bus = this;
  sub->handler = std::move(handler);
  lcm::Subscription* s = lcm_.subscribe(channel, &Subscription::on_message, sub.get());
  if (s == nullptr) throw std::runtime_error("LCM subscribe failed for '" + channel + "'");
  s->setQueueCapacity(queue_capacity_);
  subscriptions_.push_back(std::move(sub));
}

bool LcmBus::publish(const std::string& channel, const void* data, size_t size) {
  const auto* bytes = static_cast<const uint8_t*>(data);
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
  return lcm_.publish(channel, data, static_cast<unsigned int>(size)) == 0;
}

void LcmBus::start() {
  if (running_) return;
  running_ = true;
  arm();
  tick();
}

void LcmBus::tick() {
  safety_timer_.expires_after(std::chrono::milliseconds(50));
  safety_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || !running_) return;
    if (faults_)
      faults_->flush([this](const std::string& c, const uint8_t* d, size_t n) { send(c, d, n); });
    drain();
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

void LcmBus::arm() {
  fd_.async_wait(boost::asio::posix::stream_descriptor::wait_read,
                 [this](const boost::system::error_code& ec) {
                   if (ec || !running_) return;
                   drain();
                   arm();
                 });
}

void LcmBus::drain() {
  // Drain, don't single-step: handle everything that is ready, then go back to waiting.
  while (lcm_.handleTimeout(0) > 0) {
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
