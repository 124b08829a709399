// The benchmark functions' arithmetic for one candidate, shared by the CPU evaluator
// (function_tasks.cc) and the CUDA kernels (worker/evaluators/cuda_kernels.cu): the same
// operations in the same order, so that device code without fused multiply-adds (nvcc
// --fmad=false, as built here) gives the CPU's bits wherever the two cos agree.
#pragma once

#include <cmath>

#include "common/host_device.h"

namespace qdfleet::function_math {

enum class Function : int { kSphere, kRastrigin, kSphereQdax, kRastriginQdax, kRastriginProjQdax };

constexpr double kPi = 3.14159265358979323846;
constexpr double kBound = 5.12;
constexpr double kShift = 0.4 * kBound;  // where the linear-projection optima lie

// A gene as the linear-projection descriptor counts it: itself inside the box, 5.12 / x
// outside, so that leaving the box never moves the descriptor further out.
QDFLEET_HOST_DEVICE inline double clipped(double x) { return fabs(x) <= kBound ? x : kBound / x; }

QDFLEET_HOST_DEVICE inline void linear_projection(const float* x, int n, double* descriptor) {
  double first = 0, second = 0;
  for (int i = 0; i < n / 2; ++i) first += clipped(x[i]);
  for (int i = n / 2; i < n; ++i) second += clipped(x[i]);
  descriptor[0] = first;
  descriptor[1] = second;
}

QDFLEET_HOST_DEVICE inline double sphere_raw(const float* x, int n) {
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += (x[i] - kShift) * (x[i] - kShift);
  return sum;
}

QDFLEET_HOST_DEVICE inline double rastrigin_term(double x) {
  const double y = x - kShift;
  return y * y - 10 * cos(2 * kPi * y);
}

QDFLEET_HOST_DEVICE inline double rastrigin_raw(const float* x, int n) {
  double sum = 10.0 * n;
  for (int i = 0; i < n; ++i) sum += rastrigin_term(x[i]);
  return sum;
}

// 100 at the optimum (raw 0), 0 at the corner x_i = -5.12 (the worst point of the box).
QDFLEET_HOST_DEVICE inline double normalised(double raw, double worst) { return 100 * (1 - raw / worst); }

QDFLEET_HOST_DEVICE inline double sphere_lp(const float* x, int n, double* descriptor) {
  linear_projection(x, n, descriptor);
  return normalised(sphere_raw(x, n), n * (-kBound - kShift) * (-kBound - kShift));
}

QDFLEET_HOST_DEVICE inline double rastrigin_lp(const float* x, int n, double* descriptor) {
  linear_projection(x, n, descriptor);
  return normalised(rastrigin_raw(x, n), n * (10 + rastrigin_term(-kBound)));
}

// QDax's standard functions: genes p in [0, 1] read as x = 10 p - 5, the descriptor the
// first two genes.
QDFLEET_HOST_DEVICE inline double qdax_gene(float p) { return 10.0 * p - 5.0; }

QDFLEET_HOST_DEVICE inline double sphere_qdax(const float* p, int n, double* descriptor) {
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += qdax_gene(p[i]) * qdax_gene(p[i]);
  descriptor[0] = p[0];
  descriptor[1] = p[1];
  return -sum;
}

QDFLEET_HOST_DEVICE inline double rastrigin_qdax(const float* p, int n, double* descriptor) {
  double sum = 10.0 * n;
  for (int i = 0; i < n; ++i) {
    const double x = qdax_gene(p[i]);
    sum += x * x - 10 * cos(2 * kPi * x);
  }
  descriptor[0] = p[0];
  descriptor[1] = p[1];
  return -sum;
}

// QDax's rastrigin_proj: the shifted Rastrigin, negated, and the means (not sums) of the
// clipped halves.
QDFLEET_HOST_DEVICE inline double rastrigin_proj_qdax(const float* x, int n, double* descriptor) {
  linear_projection(x, n, descriptor);
  descriptor[0] /= n / 2;
  descriptor[1] /= n - n / 2;
  return -rastrigin_raw(x, n);
}

QDFLEET_HOST_DEVICE inline double evaluate(Function f, const float* x, int n, double* descriptor) {
  switch (f) {
    case Function::kSphere: return sphere_lp(x, n, descriptor);
    case Function::kRastrigin: return rastrigin_lp(x, n, descriptor);
    case Function::kSphereQdax: return sphere_qdax(x, n, descriptor);
    case Function::kRastriginQdax: return rastrigin_qdax(x, n, descriptor);
    case Function::kRastriginProjQdax: return rastrigin_proj_qdax(x, n, descriptor);
  }
  return NAN;
}

}  // namespace qdfleet::function_math
