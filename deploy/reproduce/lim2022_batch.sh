#!/usr/bin/env bash
# Lim et al. 2022's batch-size finding on the 100-DoF arm: MAP-Elites at a fixed budget of
# 2 million evaluations with batch sizes 64 ... 16,384, seeds 1 2 3 (a few minutes in all).
#   bash deploy/reproduce/lim2022_batch.sh [OUT [SEEDS]]
# Prints one row per batch size: QD score, coverage and max fitness (means over the seeds)
# and the loop's evaluations per second.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/lim2022_batch}
seeds=${2:-1 2 3}
if [ -z "${QD_BUILD_DIR:-}" ]; then
  bash deploy/install-deps.sh >/dev/null
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build -j "$(nproc)" --target qd-run >/dev/null
fi
for b in 64 128 256 512 1024 2048 4096 8192 16384; do
  bash deploy/reproduce/run.sh "$out/b$b" "$seeds" deploy/configs/lim2022/arm_batch.pbtxt -- \
    --quiet --no-plot --set "emitter { map_elites { batch_size: $b } }" >/dev/null
done
printf "%8s %12s %10s %12s %12s\n" batch "QD score" coverage "max fitness" "eval/s"
for b in 64 128 256 512 1024 2048 4096 8192 16384; do
  awk -F, -v b="$b" 'NR > 1 { n++; qd += $9; cov += $8; mx += $10; r += $7 }
    END { printf "%8d %12.1f %9.2f%% %12.5f %12.0f\n", b, qd / n, cov / n, mx / n, r / n }' \
    "$out/b$b/results.csv"
done
