cmake_minimum_required(VERSION 3.18)
project(qdfleet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(QDFLEET_BUILD_TESTS "Build the GoogleTest suite and the integration tests" ON)
option(QDFLEET_BUILD_BENCHMARKS "Build qd-bench (Google Benchmark)" ON)
# Off by default: master and workers of one fleet must share the same floating-point code,
# and -march=native can differ between machines of a cluster.
option(QDFLEET_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(QDFLEET_TSAN "Build with ThreadSanitizer (not with QDFLEET_SANITIZE)" OFF)
option(QDFLEET_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
# A fixed instruction-set level for a whole fleet, e.g. x86-64-v3 (AVX2 and FMA: the deep-RL
# learners run 2.4-3.2x faster, qd-bench-learner). Results are the same on every machine
# built at the same level and differ from another level's: build master and workers alike.
set(QDFLEET_ISA "" CACHE STRING "Instruction-set level for -march (empty: the compiler's default, x86-64)")
# The Python package (deploy/python: pybind11 and Debian's /usr/bin/python3 with numpy). Not in
# sanitizer builds, whose runtime the interpreter does not load.
if(QDFLEET_SANITIZE OR QDFLEET_TSAN)
  set(QDFLEET_PYTHON_DEFAULT OFF)
else()
  set(QDFLEET_PYTHON_DEFAULT ON)
endif()
option(QDFLEET_PYTHON "Build the qdfleet Python package" ${QDFLEET_PYTHON_DEFAULT})
if(QDFLEET_PYTHON)
  # The libraries are linked into the Python extension module too.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# All programs land in the build root: build/qd-run, build/qd-master, ...
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# No fused multiply-add contraction: the same source must give the same floating-point
# results on every architecture of a fleet (master and workers draw the same noise).
# (C++ only: the CUDA back-end's device code has its own flags, below.)
add_compile_options("$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra;-ffp-contract=off>")
if(QDFLEET_NATIVE AND QDFLEET_ISA)
  message(FATAL_ERROR "QDFLEET_NATIVE and QDFLEET_ISA exclude each other")
endif()
if(QDFLEET_NATIVE)
  add_compile_options("$<$<COMPILE_LANGUAGE:CXX>:-march=native>")
elseif(QDFLEET_ISA)
  add_compile_options("$<$<COMPILE_LANGUAGE:CXX>:-march=${QDFLEET_ISA}>")
endif()
if(QDFLEET_SANITIZE AND QDFLEET_TSAN)
  message(FATAL_ERROR "QDFLEET_SANITIZE and QDFLEET_TSAN exclude each other: use two build directories")
endif()
if(QDFLEET_SANITIZE)
  # float-divide-by-zero and float-cast-overflow are not in "undefined": a division by zero
  # or an out-of-range float-to-int conversion is a bug here (NaN and inf are checked, not
  # produced). The vptr check is off only where LCM's header needs it (common/wire).
  add_compile_options(-fsanitize=address,undefined,float-divide-by-zero,float-cast-overflow
                      -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined,float-divide-by-zero,float-cast-overflow)
endif()
if(QDFLEET_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(QDFLEET_SANITIZE OR QDFLEET_TSAN)
  # Line tables are all a sanitizer report needs (every frame's file:line); full debug info
  # (-g) made the ASan build a quarter slower (GCC: 25.0 CPU-minutes against 20.1) and
  # caught nothing more.
  add_compile_options(-g1)
endif()
# LLVM's linker where it is installed (deploy/install-deps.sh installs it): the same program,
# linked several times faster than with the default ld.bfd.
option(QDFLEET_LLD "Link with ld.lld when it is found" ON)
find_program(QDFLEET_LD_LLD ld.lld)
if(QDFLEET_LLD AND QDFLEET_LD_LLD)
  add_link_options("$<$<LINK_LANGUAGE:CXX>:-fuse-ld=lld>")
endif()

# The optional CUDA back-end of the workers (worker/evaluators/cuda_evaluator.h): AUTO builds
# it when a CUDA toolkit is found (nvcc on PATH, $CUDACXX or /usr/local/cuda), ON insists,
# OFF leaves it out. Never in sanitizer builds, whose runtimes CUDA's libraries lack.
set(QDFLEET_CUDA "AUTO" CACHE STRING "CUDA back-end: AUTO, ON or OFF")
set(QDFLEET_HAVE_CUDA OFF)
if(NOT QDFLEET_CUDA STREQUAL "OFF" AND NOT QDFLEET_SANITIZE AND NOT QDFLEET_TSAN)
  if(NOT CMAKE_CUDA_COMPILER AND NOT DEFINED ENV{CUDACXX} AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # Turing to Hopper as machine code, Hopper's PTX for later devices.
      set(CMAKE_CUDA_ARCHITECTURES 75-real 80-real 90)
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(QDFLEET_HAVE_CUDA ON)
  endif()
endif()
if(QDFLEET_CUDA STREQUAL "ON" AND NOT QDFLEET_HAVE_CUDA)
  message(FATAL_ERROR "QDFLEET_CUDA=ON but no CUDA compiler was found (or a sanitizer build)")
endif()
message(STATUS "qdfleet CUDA back-end: ${QDFLEET_HAVE_CUDA}")

find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
pkg_check_modules(NANOFLANN REQUIRED IMPORTED_TARGET nanoflann)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(Boost 1.70 REQUIRED)
find_package(Threads REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)
if(QDFLEET_PYTHON)
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    # Debian's interpreter, which has numpy (a python3 earlier on PATH may not).
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG REQUIRED)
endif()

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(master)
add_subdirectory(worker)
# The programs that are both sides at once: qd-run (master and worker threads in one
# process) and the Python module over it.
add_subdirectory(deploy/embedded)
add_subdirectory(deploy/examples/task_plugin)
if(QDFLEET_PYTHON)
  add_subdirectory(deploy/python)
endif()

if(QDFLEET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
