// cuda_kernels.h: one GPU thread a candidate, each running the host's per-candidate
// arithmetic (function_math.h, arm_scalar_math.h), compiled without fused multiply-adds.
#include <cuda_runtime.h>

#include <stdexcept>
#include <string>

#include "worker/evaluators/arm_scalar_math.h"
#include "worker/evaluators/cuda_kernels.h"

namespace qdfleet::cuda {
namespace {

constexpr int kThreadsPerBlock = 128;

__global__ void evaluate_kernel(Kernel kernel, const float* genotypes, int count, int n, double* fitness,
                                double* descriptors) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= count) return;
  const float* x = genotypes + static_cast<size_t>(i) * n;
  double* d = descriptors + 2 * static_cast<size_t>(i);
  fitness[i] = kernel.arm ? arm_math::kinematics(x, n, d) : function_math::evaluate(kernel.function, x, n, d);
}

void check(cudaError_t status, const char* what) {
  if (status != cudaSuccess) throw std::runtime_error(std::string("CUDA ") + what + ": " + cudaGetErrorString(status));
}

// Device memory for at least `count` T, grown as units grow.
template <class T>
struct DeviceBuffer {
  T* data = nullptr;
  size_t capacity = 0;
  ~DeviceBuffer() { cudaFree(data); }
  T* reserve(size_t count) {
    if (count > capacity) {
      cudaFree(data);
      data = nullptr;
      capacity = 0;
      check(cudaMalloc(reinterpret_cast<void**>(&data), count * sizeof(T)), "cudaMalloc");
      capacity = count;
    }
    return data;
  }
};

}  // namespace

std::string device_unavailable() {
  int devices = 0;
  const cudaError_t status = cudaGetDeviceCount(&devices);
  if (status != cudaSuccess)
    return std::string("no usable CUDA device (") + cudaGetErrorString(status) + "; this build needs an NVIDIA driver for CUDA " +
           std::to_string(CUDART_VERSION / 1000) + "." + std::to_string(CUDART_VERSION % 1000 / 10) + " or later)";
  if (devices == 0) return "no CUDA device";
  return "";
}

struct DeviceBatch::State {
  cudaStream_t stream = nullptr;
  DeviceBuffer<float> genotypes;
  DeviceBuffer<double> fitness, descriptors;
};

DeviceBatch::DeviceBatch() : state_(std::make_unique<State>()) {
  check(cudaStreamCreate(&state_->stream), "cudaStreamCreate");
}

DeviceBatch::~DeviceBatch() {
  if (state_->stream != nullptr) cudaStreamDestroy(state_->stream);
}

void DeviceBatch::run(const Kernel& kernel, const float* genotypes, int count, int n, double* fitness,
                      double* descriptors) {
  if (count <= 0) return;
  State& s = *state_;
  const size_t genes = static_cast<size_t>(count) * n;
  float* g = s.genotypes.reserve(genes);
  double* f = s.fitness.reserve(count);
  double* d = s.descriptors.reserve(2 * static_cast<size_t>(count));
  check(cudaMemcpyAsync(g, genotypes, genes * sizeof(float), cudaMemcpyHostToDevice, s.stream), "copy to device");
  const int blocks = (count + kThreadsPerBlock - 1) / kThreadsPerBlock;
  evaluate_kernel<<<blocks, kThreadsPerBlock, 0, s.stream>>>(kernel, g, count, n, f, d);
  check(cudaGetLastError(), "kernel launch");
  check(cudaMemcpyAsync(fitness, f, count * sizeof(double), cudaMemcpyDeviceToHost, s.stream), "copy to host");
  check(cudaMemcpyAsync(descriptors, d, 2 * count * sizeof(double), cudaMemcpyDeviceToHost, s.stream),
        "copy to host");
  check(cudaStreamSynchronize(s.stream), "kernel");
}

}  // namespace qdfleet::cuda
