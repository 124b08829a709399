#!/usr/bin/env bash
# PBT-ME against PBT and MAP-Elites at equal episodes (2,880 of at most 100 steps), the reduced configs of
# deploy/configs/pbt_me/reduced/ (16 agents, 48 children, 100-step episodes, 64-64 networks,
# 2.9e5 environment steps at most; the paper's ratios, see the configs), seeds 1 2 3:
#   [QD_ALGORITHMS="pbt_me_sac pbt_sac map_elites"] [QD_TASKS="halfcheetah_uni ant_uni"] \
#   bash deploy/reproduce/pbt_me.sh [OUT [SEEDS]]
# (default runs/pbt_me). Builds with -DQDFLEET_ISA=x86-64-v3 in build-v3/ unless QD_BUILD_DIR
# names a build. Prints per config the median over the seeds of QD score, coverage and max
# fitness, and each seed's values.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/pbt_me}
seeds=${2:-1 2 3}
source deploy/reproduce/build-v3.sh
configs=()
for task in ${QD_TASKS:-halfcheetah_uni ant_uni}; do
  for algorithm in ${QD_ALGORITHMS:-pbt_me_sac pbt_sac map_elites}; do
    configs+=("deploy/configs/pbt_me/reduced/${algorithm}_$task.pbtxt")
  done
done
bash deploy/reproduce/run.sh "$out" "$seeds" "${configs[@]}" -- --quiet --no-plot >/dev/null
bash deploy/reproduce/medians.sh "$out/results.csv" "${configs[@]}"
