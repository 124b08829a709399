#!/usr/bin/env bash
# MEMES (Flageat, Lim & Cully), Fig. 2 on the 1000-DoF arm: MEMES, MEMES-all, ME-16384,
# ME-128, ES, NS-ES, NSR-ES, NSRA-ES and ME-ES with Table 2's settings, 2,000 generations,
# for each seed (default 1 2 3). About 30 minutes a seed on a 2-core machine.
#   bash deploy/reproduce/memes.sh [OUT [SEEDS]]
# The hexapod configs (deploy/configs/memes/hexapod_*.pbtxt) are the same protocol; at
# 2,000 generations of 16,384 episodes they are days of a 2-core machine: run them on a
# fleet (qd-master + qd-worker), or cut them with --set 'budget { ... }' and say so.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/memes}
seeds=${2:-1 2 3}
bash deploy/install-deps.sh >/dev/null
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target qd-run >/dev/null
bash deploy/reproduce/run.sh "$out" "$seeds" deploy/configs/memes/arm_*.pbtxt -- --quiet
