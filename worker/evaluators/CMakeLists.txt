# The scoring function of every task: (genotypes, episode seeds) -> (fitness, descriptors,
# validity), one instance per worker thread. The CUDA back-end (cuda_evaluator.h) only where
# CMake found a CUDA toolkit; elsewhere cuda_absent.cc refuses it with the reason.
add_library(qdfleet_evaluators STATIC
  evaluator_registry.cc
  arm_evaluator.cc
  function_evaluator.cc
  robot_evaluator.cc
  null_evaluator.cc
  plugin_evaluator.cc
  external_evaluator.cc
  cuda_kernel_check.cc
)
target_link_libraries(qdfleet_evaluators PUBLIC qdfleet_tasks qdfleet_physics)
if(QDFLEET_HAVE_CUDA)
  add_library(qdfleet_cuda_kernels STATIC cuda_kernels.cu)
  target_include_directories(qdfleet_cuda_kernels PRIVATE ${PROJECT_SOURCE_DIR})
  # IEEE additions and multiplications as the host does them (-ffp-contract=off there).
  target_compile_options(qdfleet_cuda_kernels PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false>)
  set_target_properties(qdfleet_cuda_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(qdfleet_cuda_kernels PUBLIC CUDA::cudart_static)
  target_sources(qdfleet_evaluators PRIVATE cuda_evaluator.cc)
  target_link_libraries(qdfleet_evaluators PUBLIC qdfleet_cuda_kernels)
else()
  target_sources(qdfleet_evaluators PRIVATE cuda_absent.cc)
endif()
