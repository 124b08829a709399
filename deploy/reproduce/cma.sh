#!/usr/bin/env bash
# CMA-ME and CMA-MAE against MAP-Elites (Gaussian and line) on the 100-gene sphere and
# Rastrigin with linear-projection descriptors (10,000 generations of 540), and CMA-ME on the
# 1000-DoF arm at MEMES' settings (compare with deploy/reproduce/memes.sh's ME-128), for
# each seed (default 1 2 3), then the medians. About 5 minutes a CMA run on the functions and
# 12 on the arm (one core; the master's CMA-ES updates are most of it).
#   bash deploy/reproduce/cma.sh [OUT [SEEDS]]
# hexapod_cma_me.pbtxt is the same protocol on the hexapod: run it on a fleet.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/cma}
seeds=${2:-1 2 3}
bash deploy/install-deps.sh >/dev/null
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target qd-run >/dev/null
configs=(deploy/configs/cma/{sphere,rastrigin}_{cma_me,cma_mae,map_elites,line_map_elites}.pbtxt deploy/configs/cma/arm_cma_me.pbtxt)
bash deploy/reproduce/run.sh "$out" "$seeds" "${configs[@]}" -- --quiet >/dev/null
bash deploy/reproduce/medians.sh "$out/results.csv" "${configs[@]}"
