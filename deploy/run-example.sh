#!/usr/bin/env bash
# Installs dependencies, builds, and runs the arm example embedded (master + worker threads
# in one process), with progress on screen. Results land in out/<name>/ (out/arm/), which
# the example replaces each time unless you give --out, --resume or --continue.
#   bash deploy/run-example.sh [CONFIG] [qd-run options...]
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
# Only qd-run and what it links (deploy/test.sh builds the rest); Ninja for a new build directory.
generator=()
[ -f build/CMakeCache.txt ] || ! command -v ninja >/dev/null || generator=(-G Ninja)
cmake "${generator[@]}" -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target qd-run
config=${1:-deploy/configs/arm.pbtxt}
[ $# -gt 0 ] && shift
fresh=(--overwrite)
for a in "$@"; do case $a in --out | --resume | --continue | --out=* | --resume=*) fresh=() ;; esac; done
./build/qd-run "$config" "${fresh[@]}" "$@"
