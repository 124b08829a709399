#!/usr/bin/env bash
# Installs dependencies, builds, and runs the whole test suite (unit + integration + the
# fault-injection suite), then the same suite again under AddressSanitizer and
# UndefinedBehaviorSanitizer.
#   bash deploy/test.sh                    # everything (what CI runs)
#   QDFLEET_SANITIZE=0 bash deploy/test.sh # skip the sanitizer pass
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
jobs=$(nproc)

echo "== Release build and tests"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"

if [ "${QDFLEET_SANITIZE:-1}" != 0 ]; then
  echo "== ASan + UBSan build and tests"
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQDFLEET_SANITIZE=ON \
    -DQDFLEET_BUILD_BENCHMARKS=OFF
  cmake --build build-asan -j "$jobs"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp \
    ctest --test-dir build-asan --output-on-failure -j "$jobs"
fi
