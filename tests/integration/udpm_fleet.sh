#!/usr/bin/env bash
# A real qd-master and two real qd-worker processes over LCM udpm inside a private network
# namespace: exact evaluation count, a checkpoint protoc can decode, and the same archive as
# qd-run with the same seed.
source "$(dirname "$0")/lib.sh"
enter_private_netns "$@"

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
cfg="$WORK/arm.pbtxt"
cat >"$cfg" <<'CFG'
name: "it_udpm"
seed: 11
task { name: "arm" arm { dof: 50 } }
archive { cvt { cells: 256 samples: 10000 } }
emitter { map_elites { batch_size: 200 isoline { iso_sigma: 0.01 line_sigma: 0.2 } } }
budget { max_evaluations: 30000 }
output { checkpoint_every: 25 }
CFG

for i in 1 2; do
  timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
  PIDS+=("$!")
done
expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/fleet" --quiet
cp "$WORK/stdout" "$WORK/fleet.json"
[ "$(json_field "$WORK/fleet.json" evaluations)" = 30000 ] || fail "fleet evaluations: $(cat "$WORK/fleet.json")"
for p in "${PIDS[@]}"; do
  # Workers leave on the master's final status; give them a moment.
  for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
done

protoc --decode=qdfleet.checkpoint.Checkpoint -I "$QD_SOURCE_DIR" \
  "$QD_SOURCE_DIR/proto/checkpoint.proto" <"$WORK/fleet/checkpoint.pb" >"$WORK/decoded.txt" \
  || fail "protoc cannot decode the checkpoint"
grep -q "evaluations: 30000" "$WORK/decoded.txt" || fail "decoded checkpoint lacks the count"

expect_exit 0 "$QD_RUN" "$cfg" --workers 2 --out "$WORK/embedded" --quiet
a=$(digest_of "$WORK/fleet/checkpoint.pb")
b=$(digest_of "$WORK/embedded/checkpoint.pb")
[ "$a" = "$b" ] || fail "fleet archive $a differs from embedded archive $b"
# Null workers (the benchmarks' evaluator): the run spends its budget exactly, its archive is
# the same on every run (pseudo-results are a pure function of genotype and seed) and not
# the task's, and each worker reports the work bytes addressed to it.
null_run() {
  PIDS=()
  for i in 1 2; do
    timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "n$i" --null-evaluator --exit-on-done \
      2>"$WORK/null$1-w$i.err" &
    PIDS+=("$!")
  done
  expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/null$1" --quiet --no-plot
  for p in "${PIDS[@]}"; do wait "$p" || fail "null worker exit $?"; done
  [ "$(json_field "$WORK/stdout" evaluations)" = 30000 ] || fail "null fleet evaluations: $(cat "$WORK/stdout")"
  for i in 1 2; do
    grep -q "null evaluator" "$WORK/null$1-w$i.err" || fail "worker n$i does not say it runs the null evaluator"
    grep -q " [1-9][0-9]* work bytes received" "$WORK/null$1-w$i.err" || fail "worker n$i: $(tail -2 "$WORK/null$1-w$i.err")"
  done
}
null_run 1
null_run 2
n1=$(digest_of "$WORK/null1/checkpoint.pb")
[ "$n1" = "$(digest_of "$WORK/null2/checkpoint.pb")" ] || fail "two null-evaluator runs differ"
[ "$n1" != "$a" ] || fail "the null evaluator's archive is the task's"

echo "udpm_fleet: ok (digest $a, $(json_field "$WORK/fleet.json" eval_per_s) eval/s over udpm)"
