#!/usr/bin/env bash
# qd-run end to end: exact budget, outputs, SIGINT checkpoint and --resume to the same archive,
# and the CVT cache (the same archive whether the centroids were computed or loaded).
source "$(dirname "$0")/lib.sh"

cfg="$WORK/arm.pbtxt"
cat >"$cfg" <<'CFG'
name: "it_embedded"
seed: 3
task { name: "arm" arm { dof: 20 } }
archive { cvt { cells: 128 samples: 5000 } }
emitter { map_elites { batch_size: 100 isoline { iso_sigma: 0.01 line_sigma: 0.2 } } }
budget { max_evaluations: 20000 }
output { checkpoint_every: 10 }
CFG

expect_exit 0 "$QD_RUN" "$cfg" --workers 2 --out "$WORK/full" --quiet
summary="$WORK/stdout"
for key in evaluations generations wall_s setup_s eval_per_s coverage qd_score max_fitness; do
  [ -n "$(json_field "$summary" $key)" ] || fail "summary lacks $key: $(cat "$summary")"
done
[ "$(json_field "$summary" evaluations)" = 20000 ] || fail "evaluations != 20000"
[ "$(json_field "$summary" generations)" = 200 ] || fail "generations != 200"
# Where the loop's time went: the master's share within the loop, the evaluation threads'
# within theirs (2 threads), every part positive.
awk -v busy="$(json_field "$summary" master_busy_s)" -v disp="$(json_field "$summary" master_dispatch_s)" \
    -v outs="$(json_field "$summary" master_outputs_s)" -v wvar="$(json_field "$summary" worker_variation_s)" \
    -v weval="$(json_field "$summary" worker_evaluation_s)" -v n="$(json_field "$summary" evaluations)" \
    -v rate="$(json_field "$summary" eval_per_s)" 'BEGIN {
      loop = n / rate
      exit !(busy > 0 && busy <= loop && disp > 0 && outs > 0 && disp + outs < busy &&
             wvar > 0 && weval > 0 && wvar + weval <= 2 * loop) }' ||
  fail "implausible loop times: $(cat "$summary")"
rows=$(($(wc -l <"$WORK/full/metrics.csv") - 1))
[ "$rows" = 200 ] || fail "metrics.csv has $rows rows, want 200"
head -1 "$WORK/full/metrics.csv" | grep -q "generation,evaluations,wall_s,loop_s,eval_per_s,coverage,qd_score,max_fitness" \
  || fail "metrics.csv header"
"$QD_ARCHIVE" info "$WORK/full/checkpoint.pb" | grep -q "^evaluations: 20000$" || fail "checkpoint evaluations"

# One thread: the master's own thread evaluates every unit (the arm's units take
# microseconds, no pool thread is started), and the archive is the same.
expect_exit 0 "$QD_RUN" "$cfg" --workers 1 --out "$WORK/one" --quiet --no-plot
[ "$(digest_of "$WORK/one/checkpoint.pb")" = "$(digest_of "$WORK/full/checkpoint.pb")" ] \
  || fail "--workers 1: the archive differs from --workers 2's"
awk -v io="$(json_field "$WORK/stdout" master_evaluating_s)" -v wvar="$(json_field "$WORK/stdout" worker_variation_s)" \
    -v weval="$(json_field "$WORK/stdout" worker_evaluation_s)" 'BEGIN { exit !(weval > 0 && wvar + weval <= io) }' ||
  fail "--workers 1: the master's thread did not evaluate every unit: $(cat "$WORK/stdout")"

# --cvt-cache: the first run writes the centroids, the second loads them; both archives are
# the run's without a cache.
for run in cached1 cached2; do
  expect_exit 0 "$QD_RUN" "$cfg" --workers 2 --out "$WORK/$run" --quiet --no-plot --cvt-cache "$WORK/cvt"
  [ "$(digest_of "$WORK/$run/checkpoint.pb")" = "$(digest_of "$WORK/full/checkpoint.pb")" ] \
    || fail "$run: the archive differs from the run without a cache"
done
[ "$(ls "$WORK/cvt" | wc -l)" = 1 ] || fail "want one cache file: $(ls "$WORK/cvt")"

# Interrupt a slower copy of the run (one thread, bigger budget) with SIGINT, then resume it.
"$QD_RUN" "$cfg" --workers 1 --out "$WORK/part" --quiet \
  --set 'budget { max_evaluations: 100000000 }' >"$WORK/part.json" 2>"$WORK/part.err" &
pid=$!
PIDS+=("$pid")
deadline=$(deadline_after 10)
phase "waiting for the first checkpoint of the run to interrupt"
while before "$deadline" && [ ! -f "$WORK/part/checkpoint.pb" ]; do sleep 0.05; done
[ -f "$WORK/part/checkpoint.pb" ] || fail "no checkpoint after $(scaled 10) s: $(cat "$WORK/part.err")"
kill -INT "$pid"
set +e
wait "$pid"
code=$?
set -e
[ "$code" = 130 ] || fail "SIGINT exit code $code, want 130: $(cat "$WORK/part.err")"
grep -q '"completed":false' "$WORK/part.json" || fail "interrupted run not marked incomplete"
gen=$("$QD_ARCHIVE" info "$WORK/part/checkpoint.pb" | sed -n 's/^generation: //p')
[ "$gen" -gt 0 ] || fail "no generation checkpointed"

# Resume to 100 generations past the interruption, wherever the signal landed, and compare
# with an uninterrupted run of that budget: the check never depends on timing.
target=$(((gen + 100) * 100))
expect_exit 0 "$QD_RUN" "$cfg" --workers 2 --out "$WORK/reference" --quiet --no-plot \
  --set "budget { max_evaluations: $target }"
expect_exit 0 "$QD_RUN" --resume "$WORK/part/checkpoint.pb" --out "$WORK/part" --workers 2 --quiet \
  --set "budget { max_evaluations: $target }"
[ "$(digest_of "$WORK/part/checkpoint.pb")" = "$(digest_of "$WORK/reference/checkpoint.pb")" ] \
  || fail "resumed archive differs from an uninterrupted run of $target evaluations"
rows=$(($(wc -l <"$WORK/part/metrics.csv") - 1))
[ "$rows" = $((gen + 100)) ] || fail "resumed metrics.csv has $rows rows, want $((gen + 100))"
"$QD_ARCHIVE" info "$WORK/part/checkpoint.pb" | grep -q "^epoch: 1$" || fail "epoch not incremented"
echo "embedded_run: ok (interrupted at generation $gen)"
