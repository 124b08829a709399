#!/usr/bin/env bash
# Corrected metrics: --reevaluate R --resume CHECKPOINT.
#   reevaluate.sh embedded  qd-run: the JSON line, the corrected outputs, the original run's
#                           files untouched, the deterministic arm unchanged, bad input (exit 2)
#   reevaluate.sh udpm      qd-master + two qd-worker processes over udpm (private network
#                           namespace) give the corrected archive qd-run gives
source "$(dirname "$0")/lib.sh"
case_name=${1:?usage: reevaluate.sh embedded|udpm}
[ "$case_name" = udpm ] && enter_private_netns "$@"

noisy="$WORK/noisy.pbtxt"
cat >"$noisy" <<'CFG'
name: "it_reeval"
seed: 9
task { name: "arm" arm { dof: 8 genotype_noise: 0.01 fitness_noise: 0.01 descriptor_noise: 0.01 } }
archive { grid { shape: [16, 16] } }
emitter { map_elites { batch_size: 64 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 4000 }
CFG

# json_value FILE KEY: any field of the one-line JSON (numbers, null, true/false).
json_value() {
  sed -n "s/.*\"$2\":\([^,}]*\).*/\1/p" "$1"
}

expect_exit 0 "$QD_RUN" "$noisy" --workers 2 --out "$WORK/run" --quiet
cp "$WORK/stdout" "$WORK/run.json"
original_sum=$(cd "$WORK/run" && sha256sum checkpoint.pb metrics.csv)
elites=$("$QD_ARCHIVE" info "$WORK/run/checkpoint.pb" | sed -n 's/^filled: //p')
[ "$elites" -gt 50 ] || fail "too few elites ($elites) to re-evaluate"

if [ "$case_name" = udpm ]; then
  url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  for i in 1 2; do
    timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
    PIDS+=("$!")
  done
  expect_exit 0 timeout 120 "$QD_MASTER" --reevaluate 8 --resume "$WORK/run/checkpoint.pb" \
    --lcm-url "$url" --out "$WORK/fleet" --quiet --no-plot
  cp "$WORK/stdout" "$WORK/fleet.json"
  [ "$(json_value "$WORK/fleet.json" evaluations)" = $((elites * 8)) ] \
    || fail "fleet evaluations: $(cat "$WORK/fleet.json")"
  [ "$(json_value "$WORK/fleet.json" completed)" = true ] || fail "fleet re-evaluation incomplete"
  expect_exit 0 "$QD_RUN" --reevaluate 8 --resume "$WORK/run/checkpoint.pb" --workers 2 \
    --out "$WORK/embedded" --quiet --no-plot
  a=$(digest_of "$WORK/fleet/checkpoint.pb")
  b=$(digest_of "$WORK/embedded/checkpoint.pb")
  [ "$a" = "$b" ] || fail "fleet corrected archive $a differs from qd-run's $b"
  [ "$(json_value "$WORK/fleet.json" corrected_qd_score)" = "$(json_value "$WORK/stdout" corrected_qd_score)" ] \
    || fail "fleet and qd-run corrected QD scores differ"
  [ "$original_sum" = "$(cd "$WORK/run" && sha256sum checkpoint.pb metrics.csv)" ] \
    || fail "the original checkpoint or metrics.csv changed"
  echo "reevaluate udpm: ok (digest $a)"
  exit 0
fi

# The default output directory is <checkpoint's directory>/corrected.
expect_exit 0 "$QD_RUN" --reevaluate 8 --resume "$WORK/run/checkpoint.pb" --workers 2
json="$WORK/reeval.json"
cp "$WORK/stdout" "$json"
grep -q "re-evaluating the $elites elites" "$WORK/stderr" || fail "no start-up line: $(cat "$WORK/stderr")"
grep -q "archive loss" "$WORK/stderr" || fail "no closing line on stderr: $(cat "$WORK/stderr")"
for key in reevaluations elites evaluations wall_s eval_per_s original_coverage original_qd_score \
           original_max_fitness corrected_coverage corrected_qd_score corrected_max_fitness \
           archive_loss_percent elites_dropped elites_moved invalid_evaluations completed quarantined; do
  [ -n "$(json_value "$json" $key)" ] || fail "JSON lacks $key: $(cat "$json")"
done
[ "$(json_value "$json" reevaluations)" = 8 ] || fail "reevaluations != 8"
[ "$(json_value "$json" elites)" = "$elites" ] || fail "elites != $elites"
[ "$(json_value "$json" evaluations)" = $((elites * 8)) ] || fail "evaluations != elites x 8"
[ "$(json_value "$json" completed)" = true ] || fail "not completed"
[ "$(json_value "$json" original_qd_score)" = "$(json_value "$WORK/run.json" qd_score)" ] \
  || fail "original_qd_score differs from the run's qd_score"
awk -v l="$(json_value "$json" archive_loss_percent)" 'BEGIN { exit !(l > 0 && l < 100) }' \
  || fail "archive loss $(json_value "$json" archive_loss_percent) not in (0, 100)"

out="$WORK/run/corrected"
for f in checkpoint.pb elites.csv corrected.json archive.png; do
  [ -s "$out/$f" ] || fail "corrected output lacks $f"
done
cmp -s "$out/corrected.json" "$json" || fail "corrected.json differs from the JSON line"
rows=$(($(wc -l <"$out/elites.csv") - 1))
[ "$rows" = "$elites" ] || fail "elites.csv has $rows rows, want $elites"
info=$("$QD_ARCHIVE" info "$out/checkpoint.pb")
[ "$(sed -n 's/^filled: //p' <<<"$info")" = "$(json_value "$json" corrected_filled)" ] \
  || fail "corrected checkpoint's filled count differs from the JSON"
[ "$(sed -n 's/^qd_score: //p' <<<"$info")" = "$(json_value "$json" corrected_qd_score)" ] \
  || fail "corrected checkpoint's QD score differs from the JSON"
grep -q "^corrected: medians of 8 re-evaluations per elite$" <<<"$info" || fail "info does not mark the corrected archive"
[ "$original_sum" = "$(cd "$WORK/run" && sha256sum checkpoint.pb metrics.csv)" ] \
  || fail "the original checkpoint or metrics.csv changed"

# Same seed, same R: the same corrected archive; --out elsewhere.
expect_exit 0 "$QD_RUN" --reevaluate 8 --resume "$WORK/run/checkpoint.pb" --workers 1 \
  --out "$WORK/again" --quiet --no-plot
[ "$(digest_of "$WORK/again/checkpoint.pb")" = "$(digest_of "$out/checkpoint.pb")" ] \
  || fail "a second re-evaluation gave another corrected archive"
[ ! -e "$WORK/again/archive.png" ] || fail "--no-plot drew archive.png"

# The deterministic arm: the corrected archive holds exactly the original elites.
plain="$WORK/plain.pbtxt"
sed 's/ genotype_noise: 0.01 fitness_noise: 0.01 descriptor_noise: 0.01//' "$noisy" >"$plain"
expect_exit 0 "$QD_RUN" "$plain" --workers 2 --out "$WORK/plain" --quiet --no-plot
expect_exit 0 "$QD_RUN" --reevaluate 3 --resume "$WORK/plain/checkpoint.pb" --workers 2 --quiet --no-plot
[ "$(json_value "$WORK/stdout" archive_loss_percent)" = 0 ] || fail "deterministic loss: $(cat "$WORK/stdout")"
for f in plain/checkpoint.pb plain/corrected/checkpoint.pb; do
  "$QD_ARCHIVE" export "$WORK/$f" --format csv --genotypes --out "$WORK/$(dirname "$f" | tr / _).csv" 2>/dev/null
done
cmp -s "$WORK/plain.csv" "$WORK/plain_corrected.csv" || fail "deterministic corrected archive differs"

# Bad input: exit 2, a message naming the problem, and nothing written.
expect_exit 2 "$QD_RUN" --reevaluate 0 --resume "$WORK/run/checkpoint.pb"
expect_stderr "--reevaluate"
expect_exit 2 "$QD_RUN" --reevaluate 8
expect_stderr "needs --resume"
expect_exit 2 "$QD_RUN" "$noisy" --reevaluate 8
expect_stderr "needs --resume"
expect_exit 2 "$QD_MASTER" --reevaluate 8 --resume "$WORK/run/checkpoint.pb" --out "$WORK/run"
expect_stderr "must not overwrite"
expect_exit 2 "$QD_RUN" --reevaluate 8 --resume "$WORK/run/checkpoint.pb" --set 'budget { max_evaluations: 9 }'
expect_stderr "budget"
expect_exit 2 "$QD_RUN" --reevaluate 8 --resume "$WORK/missing.pb"
expect_stderr "cannot open checkpoint"
[ "$original_sum" = "$(cd "$WORK/run" && sha256sum checkpoint.pb metrics.csv)" ] \
  || fail "the original checkpoint or metrics.csv changed"
echo "reevaluate embedded: ok ($elites elites, loss $(json_value "$json" archive_loss_percent)%)"
