// A small coordinate buffer for the kernels of cell location and k-means.
#pragma once

#include <vector>

namespace qdfleet {

constexpr int kMaxDimOnStack = 16;

// A small coordinate buffer: on the stack unless the dimension is unusually large.
class Coords {
 public:
  explicit Coords(int dim) : data_(stack_) {
    if (dim > kMaxDimOnStack) {
      heap_.resize(dim);
      data_ = heap_.data();
    }
  }
  Coords(const Coords&) = delete;
  Coords& operator=(const Coords&) = delete;
  double* data() { return data_; }
  double& operator[](int k) { return data_[k]; }

 private:
  double stack_[kMaxDimOnStack];
  std::vector<double> heap_;
  double* data_;
};

}  // namespace qdfleet
