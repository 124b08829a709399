#!/usr/bin/env bash
# qd-run of ant_omni on 2 workers over 1,200 evaluations (6 generations): cells fill and the
# QD score grows.
set -euo pipefail
qd_run="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/cfg.pbtxt" <<'CFG'
name: "physics_ant_omni_run"
seed: 5
task { name: "ant_omni" }
archive { grid { shape: [100, 100] } }
emitter { map_elites { batch_size: 200 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 1200 }
scheduler { unit_size: 25 lease_floor_s: 30 }
output { checkpoint_every: 0 }
CFG
"$qd_run" "$work/cfg.pbtxt" --workers 2 --out "$work/out" --quiet >"$work/summary.json"
cat "$work/summary.json"
csv="$work/out/metrics.csv"
rows=$(($(wc -l <"$csv") - 1))
[ "$rows" = 6 ] || { echo "metrics.csv has $rows rows, want 6"; exit 1; }
# Columns: generation,evaluations,wall_s,loop_s,eval_per_s,coverage,qd_score,max_fitness
first=$(sed -n 2p "$csv")
last=$(tail -1 "$csv")
awk -F, -v f="$first" -v l="$last" 'BEGIN {
  split(f, a, ","); split(l, b, ",");
  if (!(b[6] > 0)) { print "no cells filled"; exit 1 }
  if (!(b[7] > a[7])) { print "QD score did not grow: " a[7] " -> " b[7]; exit 1 }
  print "coverage " a[6] " -> " b[6] ", qd_score " a[7] " -> " b[7]
}'
