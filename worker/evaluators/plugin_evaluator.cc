#include "worker/evaluators/plugin_evaluator.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/config_error.h"

namespace qdfleet {

namespace {

// Guard values after the last result: a plugin has no reason to write these exact bits.
constexpr uint64_t kGuardBits = 0x7ff4'dead'beef'0001ull;  // a signalling NaN
constexpr uint8_t kGuardByte = 0xa5;
constexpr int32_t kGuardSteps = std::numeric_limits<int32_t>::min();

double guard_double() {
  double d;
  std::memcpy(&d, &kGuardBits, sizeof d);
  return d;
}

bool is_guard(double d) {
  uint64_t bits;
  std::memcpy(&bits, &d, sizeof bits);
  return bits == kGuardBits;
}

}  // namespace

PluginEvaluator::PluginEvaluator(const config::TaskConfig& task) : task_(task) {
  char error[1024] = {};
  evaluator_ = task_.api().create_evaluator(task_.handle(), error, sizeof error);
  if (evaluator_ == nullptr)
    throw ConfigError(task_.what() + " cannot create an evaluator: " +
                      (error[0] ? std::string(error, strnlen(error, sizeof error)) : "no reason given"));
}

PluginEvaluator::~PluginEvaluator() { task_.api().destroy_evaluator(evaluator_); }

void PluginEvaluator::evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness,
                               double* descriptors, uint8_t* valid, int32_t* steps) {
  const int d = descriptor_dim();
  const int episode_length = task_.info().episode_length;
  const size_t n = static_cast<size_t>(count);
  // Unwritten results stay NaN (invalid); the slot after the last holds a guard.
  fitness_.assign(n + 1, std::numeric_limits<double>::quiet_NaN());
  descriptors_.assign(n * d + 1, std::numeric_limits<double>::quiet_NaN());
  valid_.assign(n + 1, 0);
  steps_.assign(episode_length > 0 ? n + 1 : 0, 0);
  fitness_[n] = guard_double();
  descriptors_[n * d] = guard_double();
  valid_[n] = kGuardByte;
  if (episode_length > 0) steps_[n] = kGuardSteps;
  char error[1024] = {};
  const int status = task_.api().evaluate(evaluator_, genotypes, count, seeds, fitness_.data(), descriptors_.data(),
                                          valid_.data(), episode_length > 0 ? steps_.data() : nullptr, error,
                                          sizeof error);
  if (status != 0)
    throw std::runtime_error(task_.what() + " failed to evaluate " + std::to_string(count) + " candidates: " +
                             (error[0] ? std::string(error, strnlen(error, sizeof error)) : "no reason given"));
  if (!is_guard(fitness_[n]) || !is_guard(descriptors_[n * d]) || valid_[n] != kGuardByte ||
      (episode_length > 0 && steps_[n] != kGuardSteps))
    throw std::runtime_error(task_.what() + " wrote more results than " + std::to_string(count) + " candidates of " +
                             std::to_string(d) + " descriptor values have (does it declare the descriptor_dim it "
                             "writes?)");
  for (size_t i = 0; i < n; ++i) {
    if (episode_length > 0 && (steps_[i] < 0 || steps_[i] > episode_length))
      throw std::runtime_error(task_.what() + " reports " + std::to_string(steps_[i]) + " steps for candidate " +
                               std::to_string(i) + ", outside [0, " + std::to_string(episode_length) + "]");
    fitness[i] = fitness_[i];
    valid[i] = valid_[i] != 0;
  }
  std::copy(descriptors_.begin(), descriptors_.begin() + static_cast<std::ptrdiff_t>(n * d), descriptors);
  if (steps != nullptr) {
    if (episode_length > 0) {
      for (size_t i = 0; i < n; ++i) steps[i] = valid[i] ? steps_[i] : 0;
    } else {
      std::fill(steps, steps + count, 0);
    }
  }
}

}  // namespace qdfleet
