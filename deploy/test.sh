#!/usr/bin/env bash
# Installs dependencies, builds, and runs the whole test suite (unit + integration).
#   bash deploy/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
ctest --test-dir build --output-on-failure -j "$(nproc)"
