// The optional CUDA back-end: the arm and the benchmark functions evaluated one candidate a
// GPU thread, a unit at a time (one host-to-device copy of its genotypes, one kernel, one
// copy back). Built when CMake finds a CUDA toolkit (QDFLEET_CUDA); selected with
// --device cuda on qd-worker and qd-run. Results: the benchmark functions' arithmetic is the
// CPU's own (function_math.h; sphere and sphere_qdax bit for bit, the Rastrigin variants
// within the device cos's last bits), the arm's within arm_math::kArmDescriptorTolerance
// and kArmFitnessTolerance (arm_scalar_math.h).
#pragma once

#include <memory>
#include <string>

#include "proto/config.pb.h"
#include "common/tasks/evaluator.h"

namespace qdfleet {

// Whether this build has the back-end (CMake found a CUDA toolkit).
bool cuda_built();
// "" when a CUDA device can run the kernels here, else why not (no back-end in this build,
// no driver, no device).
std::string cuda_unavailable();
// "" when `config`'s task has a CUDA kernel, else why not. Checks the task's name and options
// only (see make_task_spec for the rest).
std::string cuda_kernel_missing(const config::TaskConfig& config);
// The value of a --device option ("cpu" or "cuda"): true for cuda, after checking that a
// device is usable here. Throws ConfigError (exit code 2) for another value or when none is.
bool cuda_device_option(const std::string& value);
// The CUDA evaluator of `config`'s task on device 0, after make_task_spec's checks. Throws
// ConfigError when the task has no kernel or no device is usable.
std::unique_ptr<Evaluator> make_cuda_evaluator(const config::TaskConfig& config);

}  // namespace qdfleet
