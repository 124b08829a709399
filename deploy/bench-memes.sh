#!/usr/bin/env bash
# MEMES against MAP-Elites on the 1000-DoF arm at an equal evaluation budget (not a test).
#   bash deploy/bench-memes.sh [EVALUATIONS] [SEEDS...]
# defaults: 1,000,000 evaluations, seeds 1 2 3; qd-run with 2 worker threads.
# Configs: deploy/configs/memes_arm.pbtxt (32 x 512, sigma 0.02, lr 0.01) and
# deploy/configs/map_elites_arm1000.pbtxt (batch 16,384, isoline 0.01 / 0.1).
# Prints per run: QD score, coverage, max fitness, eval/s, generations/s, master seconds
# per generation in the emitter (ask / novelty / tell) and bytes on the wire per evaluation.
set -euo pipefail
cd "$(dirname "$0")/.."
budget=${1:-1000000}
shift || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 2 3)
bin=${QD_BUILD_DIR:-build}
[ -x "$bin/qd-run" ] || { echo "no $bin/qd-run: build first (bash deploy/run-example.sh builds it)" >&2; exit 2; }
out=$(mktemp -d /tmp/qdfleet-memes-XXXXXX)
trap 'rm -rf "$out"' EXIT

field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p"; }

printf "%-11s %4s %10s %9s %9s %9s %7s %22s %12s\n" algorithm seed qd_score coverage max_fit eval/s gen/s \
  "ms/gen ask/nov/tell" "bytes/eval"
declare -A sum_qd sum_cov sum_max
for algo in memes map_elites; do
  config=deploy/configs/memes_arm.pbtxt
  [ "$algo" = map_elites ] && config=deploy/configs/map_elites_arm1000.pbtxt
  for seed in "${seeds[@]}"; do
    json=$("$bin/qd-run" "$config" --workers 2 --quiet --no-plot --overwrite --out "$out/$algo-$seed" \
      --set "seed: $seed budget { max_evaluations: $budget }")
    gens=$(echo "$json" | field generations)
    wall=$(echo "$json" | field wall_s)
    awk -v a="$algo" -v s="$seed" -v qd="$(echo "$json" | field qd_score)" \
        -v cov="$(echo "$json" | field coverage)" -v mx="$(echo "$json" | field max_fitness)" \
        -v rate="$(echo "$json" | field eval_per_s)" -v g="$gens" -v w="$wall" \
        -v ask="$(echo "$json" | field emitter_ask_s)" -v nov="$(echo "$json" | field emitter_novelty_s)" \
        -v tell="$(echo "$json" | field emitter_tell_s)" -v wb="$(echo "$json" | field work_bytes_per_eval)" \
        -v rb="$(echo "$json" | field result_bytes_per_eval)" 'BEGIN {
      printf "%-11s %4s %10.2f %8.2f%% %9.4f %9.0f %7.2f %8.1f/%5.1f/%6.1f %6.0f+%-5.0f\n", a, s, qd, cov, mx,
             rate, g / w, 1000 * ask / g, 1000 * nov / g, 1000 * tell / g, wb, rb }'
    sum_qd[$algo]+="$(echo "$json" | field qd_score) "
    sum_cov[$algo]+="$(echo "$json" | field coverage) "
    sum_max[$algo]+="$(echo "$json" | field max_fitness) "
  done
done
echo
echo "mean over seeds ${seeds[*]} at $budget evaluations (bytes/eval: work units + results):"
for algo in memes map_elites; do
  awk -v a="$algo" -v q="${sum_qd[$algo]}" -v c="${sum_cov[$algo]}" -v m="${sum_max[$algo]}" 'BEGIN {
    n = split(q, Q, " "); split(c, C, " "); split(m, M, " ")
    for (i = 1; i <= n; i++) { sq += Q[i]; sc += C[i]; sm += M[i] }
    printf "  %-11s qd_score %.2f  coverage %.2f%%  max_fitness %.4f\n", a, sq / n, sc / n, sm / n }'
done
