// The byte layout of a learner's saved state (Td3::save, Sac::save): a magic tag, then
// int64 counts and float vectors, each vector as its int64 length and its values.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "common/learning/adam.h"

namespace qdfleet {
namespace learner_bytes {

inline void put_integer(std::string& out, int64_t v) { out.append(reinterpret_cast<const char*>(&v), sizeof(v)); }

inline void put_vector(std::string& out, const Eigen::VectorXf& v) {
  put_integer(out, v.size());
  out.append(reinterpret_cast<const char*>(v.data()), sizeof(float) * v.size());
}

inline void put_adam(std::string& out, const nn::Adam<float>& a) {
  put_integer(out, a.steps());
  put_vector(out, a.first_moment());
  put_vector(out, a.second_moment());
}

// Reads what the put_ functions wrote; throws std::runtime_error naming `what` on bytes
// that do not fit.
class Reader {
 public:
  Reader(const std::string& bytes, std::string what) : b_(bytes), what_(std::move(what)) {}
  // Checks and skips the magic tag.
  void magic(const char* tag, size_t size) {
    if (b_.size() < size || b_.compare(0, size, tag, size) != 0) fail("not a saved learner");
    at_ = size;
  }
  int64_t integer() {
    int64_t v;
    take(&v, sizeof(v));
    return v;
  }
  Eigen::VectorXf vector(int64_t expected) {
    if (integer() != expected) fail("network of another size");
    Eigen::VectorXf v(expected);
    take(v.data(), sizeof(float) * static_cast<size_t>(expected));
    return v;
  }
  // An Adam state for `n` parameters, restored into a copy of `like`.
  nn::Adam<float> adam(const nn::Adam<float>& like, int64_t n) {
    nn::Adam<float> a = like;
    const int64_t t = integer();
    Eigen::VectorXf m = vector(n), v = vector(n);
    a.restore(t, std::move(m), std::move(v));
    return a;
  }
  void take(void* out, size_t n) {
    if (n > b_.size() - at_) fail("truncated");
    std::memcpy(out, b_.data() + at_, n);
    at_ += n;
  }
  bool done() const { return at_ == b_.size(); }
  [[noreturn]] void fail(const std::string& why) const { throw std::runtime_error(what_ + ": " + why); }

 private:
  const std::string& b_;
  std::string what_;
  size_t at_ = 0;
};

}  // namespace learner_bytes
}  // namespace qdfleet
