// The CUDA back-end's device side behind a plain C++ interface (no CUDA types), so that only
// cuda_kernels.cu is compiled by nvcc.
#pragma once

#include <memory>
#include <string>

#include "common/tasks/function_math.h"

namespace qdfleet::cuda {

// "" when device 0 can run the kernels, else why not (no driver, no device).
std::string device_unavailable();

// What a kernel computes for each candidate.
struct Kernel {
  bool arm = false;  // arm_math::kinematics, else function_math::evaluate(function, ...)
  function_math::Function function = function_math::Function::kSphere;
};

// One evaluator's device memory and stream.
class DeviceBatch {
 public:
  DeviceBatch();  // throws std::runtime_error when CUDA fails
  ~DeviceBatch();
  DeviceBatch(const DeviceBatch&) = delete;
  DeviceBatch& operator=(const DeviceBatch&) = delete;
  // Evaluates `count` genotypes of n genes (host memory, contiguous) on the device, one thread
  // a candidate: fitness[count] and descriptors[2 * count] come back to host memory. Throws
  // std::runtime_error when CUDA fails.
  void run(const Kernel& kernel, const float* genotypes, int count, int n, double* fitness, double* descriptors);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace qdfleet::cuda
