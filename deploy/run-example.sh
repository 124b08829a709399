#!/usr/bin/env bash
# Installs dependencies, builds, and runs the arm example embedded (master + worker threads
# in one process), with progress on screen. Results land in out/arm/.
#   bash deploy/run-example.sh [CONFIG] [qd-run options...]
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
config=${1:-deploy/configs/arm.pbtxt}
[ $# -gt 0 ] && shift
./build/qd-run "$config" "$@"
