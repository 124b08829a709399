// cuda_evaluator.h in a build without a CUDA toolkit: every request for the back-end is
// refused with the reason.
#include "common/config_error.h"
#include "worker/evaluators/cuda_evaluator.h"

namespace qdfleet {

bool cuda_built() { return false; }

std::string cuda_unavailable() {
  return "this build has no CUDA back-end (CMake found no CUDA toolkit; see QDFLEET_CUDA)";
}

std::unique_ptr<Evaluator> make_cuda_evaluator(const config::TaskConfig&) { throw ConfigError(cuda_unavailable()); }

}  // namespace qdfleet
