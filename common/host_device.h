// QDFLEET_HOST_DEVICE marks a function that nvcc compiles for the host and the GPU alike (the
// CUDA back-end's kernels run the host's per-candidate code); a plain C++ compiler sees an
// ordinary inline function.
#pragma once

#ifdef __CUDACC__
#define QDFLEET_HOST_DEVICE __host__ __device__
#else
#define QDFLEET_HOST_DEVICE
#endif
