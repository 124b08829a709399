#!/usr/bin/env bash
# Runs experiment configs for several seeds with qd-run and tabulates their summaries.
#   bash deploy/reproduce/run.sh OUT "SEEDS" CONFIG... [-- qd-run options]
# Each run goes to OUT/<config name>/seed<S>/ (checkpoint, metrics.csv, plots); its summary
# line is appended to OUT/results.csv; a finished run (its summary present) is not rerun.
# Prints, per config, the mean and the per-seed values of QD score, coverage and max fitness.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=$1 seeds=$2
shift 2
configs=()
while [ $# -gt 0 ] && [ "$1" != -- ]; do configs+=("$1"); shift; done
[ $# -gt 0 ] && shift
extra=("$@")
build=${QD_BUILD_DIR:-build}
workers=${QD_WORKERS:-$(nproc)}
mkdir -p "$out"
results=$out/results.csv
[ -f "$results" ] || echo "config,seed,generations,evaluations,paper_evaluations,wall_s,eval_per_s,coverage,qd_score,max_fitness" >"$results"
field() { sed -n "s/.*\"$2\":\([^,}]*\).*/\1/p" "$1"; }
for cfg in "${configs[@]}"; do
  name=$(basename "$cfg" .pbtxt)
  for seed in $seeds; do
    dir=$out/$name/seed$seed
    if [ -s "$dir/summary.json" ]; then continue; fi
    mkdir -p "$dir"
    echo "== $name seed $seed ($(date +%H:%M:%S))" >&2
    "$build/qd-run" "$cfg" --workers "$workers" --out "$dir" --set "seed: $seed" "${extra[@]}" \
      >"$dir/summary.json.tmp"
    mv "$dir/summary.json.tmp" "$dir/summary.json"
    s=$dir/summary.json
    echo "$name,$seed,$(field "$s" generations),$(field "$s" evaluations),$(field "$s" paper_evaluations),$(field "$s" wall_s),$(field "$s" eval_per_s),$(field "$s" coverage),$(field "$s" qd_score),$(field "$s" max_fitness)" >>"$results"
  done
done
# One row per config: mean (and the seeds' values) of QD score, coverage, max fitness.
awk -F, 'NR > 1 {
  n[$1]++; qd[$1] += $9; cov[$1] += $8; mx[$1] += $10; t[$1] += $6
  qds[$1] = qds[$1] (qds[$1] == "" ? "" : " / ") sprintf("%.1f", $9)
  order[$1] = order[$1] ? order[$1] : NR
} END {
  printf "%-24s %6s %22s %10s %12s %9s  %s\n", "config", "seeds", "QD score (mean)", "coverage", "max fitness", "wall s", "QD score per seed"
  for (c in n) printf "%-24s %6d %22.2f %9.2f%% %12.5g %9.0f  %s\n", c, n[c], qd[c] / n[c], cov[c] / n[c], mx[c] / n[c], t[c] / n[c], qds[c] | "sort"
}' "$results"
