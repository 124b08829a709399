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

# Bytes the kernel delivers to the shared group and to the workers' own addresses.
reset_counters() {
  nft delete table inet qdcount 2>/dev/null || true
  nft add table inet qdcount
  nft add chain inet qdcount in '{ type filter hook input priority 0; }'
  nft add rule inet qdcount in ip daddr 239.255.76.67 counter comment '"shared"'
  nft add rule inet qdcount in ip daddr 239.255.128.0/17 counter comment '"own"'
}
counted() { nft list chain inet qdcount in | sed -n "s/.*counter packets [0-9]* bytes \([0-9]*\) comment \"$1\".*/\1/p"; }
reset_counters

for i in 1 2; do
  timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
  PIDS+=("$!")
done
expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/fleet" --quiet
cp "$WORK/stdout" "$WORK/fleet.json"
# The work units (about 200 bytes an evaluation) went to the workers' own addresses and the
# results to the master's; the shared group carried the rest (requests, heartbeats, status).
own=$(counted own) shared=$(counted shared)
[ "$own" -gt $((30000 * 150)) ] && [ "$own" -gt $((3 * shared)) ] || fail "own addresses $own bytes, shared group $shared"
[ "$(json_field "$WORK/fleet.json" evaluations)" = 30000 ] || fail "fleet evaluations: $(cat "$WORK/fleet.json")"
[ "$(json_field "$WORK/fleet.json" results_via_reply_address)" -gt 0 ] || fail "no result came to the master's address"
# The evaluation threads' times are known only in their own process.
[ "$(json_field "$WORK/fleet.json" worker_evaluation_s)" = null ] || fail "a fleet master reports worker times"
for p in "${PIDS[@]}"; do
  # Workers leave on the master's final status; give them a moment.
  for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
done

# config.proto as the build wrote it (its algorithms filled in) comes first on the path.
protoc --decode=qdfleet.checkpoint.Checkpoint -I "${QD_PROTO_ROOT:?}" -I "$QD_SOURCE_DIR" \
  "$QD_SOURCE_DIR/proto/checkpoint.proto" <"$WORK/fleet/checkpoint.pb" >"$WORK/decoded.txt" \
  || fail "protoc cannot decode the checkpoint"
grep -q "evaluations: 30000" "$WORK/decoded.txt" || fail "decoded checkpoint lacks the count"

expect_exit 0 "$QD_RUN" "$cfg" --workers 2 --out "$WORK/embedded" --quiet
a=$(digest_of "$WORK/fleet/checkpoint.pb")
b=$(digest_of "$WORK/embedded/checkpoint.pb")
[ "$a" = "$b" ] || fail "fleet archive $a differs from embedded archive $b"
# dropping NAME PREFIX WARNING: a fleet run while nftables drops the datagrams to own
# addresses whose LCM channel name starts with the 4 bytes PREFIX (UDP payload byte 8; LCM's
# self test, a message to itself, still passes). The master must say WARNING (a regex) and
# end with the archive of the run above.
dropping() {
  nft add table inet qdblock
  nft add chain inet qdblock in '{ type filter hook input priority -10; }'
  nft add rule inet qdblock in ip daddr 239.255.128.0/17 @th,128,32 "$2" drop
  PIDS=()
  for i in 1 2; do
    timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
    PIDS+=("$!")
  done
  expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/$1" --no-plot
  for p in "${PIDS[@]}"; do wait "$p" || fail "worker exit $?"; done
  grep -qE "$3" "$WORK/stderr" || fail "$1: no fallback warning: $(grep -i warning "$WORK/stderr" | head -3)"
  [ "$(digest_of "$WORK/$1/checkpoint.pb")" = "$a" ] || fail "the archive of $1 differs"
  nft delete table inet qdblock
}
# The work units sent to own addresses ("QD/W"; a switch that forwards the shared group
# only): the master sees the workers report none of the units sent there and sends them on
# the shared group.
dropping blocked 0x51442f57 "worker w[12] has not received the units sent to its own address"
# The results and requests sent to the master's own address ("QD/R"): the workers'
# heartbeats report answers sent there that never arrive, and after 3 s the master has them
# answer on the shared group.
dropping no-replies 0x51442f52 "the answers of worker w[12] to the master's own address do not arrive"

# A firewall that drops the own addresses altogether: the workers' LCM self test there
# fails, and they hear their units on the shared group only, with a warning.
nft add table inet qdblock
nft add chain inet qdblock in '{ type filter hook input priority -10; }'
nft add rule inet qdblock in ip daddr 239.255.128.0/17 drop
timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w1" --exit-on-done 2>"$WORK/fw-w1.err" &
PIDS=("$!")
expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/firewall" --quiet
wait "${PIDS[0]}" || fail "worker exit $? behind the firewall: $(cat "$WORK/fw-w1.err")"
grep -q "cannot hear units on its own address" "$WORK/fw-w1.err" || fail "no warning: $(cat "$WORK/fw-w1.err")"
[ "$(digest_of "$WORK/firewall/checkpoint.pb")" = "$a" ] || fail "the archive behind the firewall differs"
nft delete table inet qdblock

# --shared-group-only on the master: no unit to the own addresses, the same archive.
reset_counters
PIDS=()
for i in 1 2; do
  timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
  PIDS+=("$!")
done
expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/shared" --quiet --shared-group-only
for p in "${PIDS[@]}"; do wait "$p" || fail "worker exit $?"; done
# (The workers' LCM self tests, one small message each, are all that reach their addresses.)
[ "$(counted own)" -lt 1000 ] || fail "--shared-group-only sent $(counted own) bytes to own addresses"
[ "$(json_field "$WORK/stdout" results_via_reply_address)" = 0 ] || fail "--shared-group-only: results on the master's address"
[ "$(digest_of "$WORK/shared/checkpoint.pb")" = "$a" ] || fail "the shared-group archive differs"

# MAP-Elites children name their parents (scheduler.parent_references). Half the parent
# announcements lost ("QD/P" on the shared group): the workers ask for what they lack, the
# master sends it again, and the archive is the same as without references (the default:
# every parent whole in its unit, and no announcement).
nft add table inet qdblock
nft add chain inet qdblock in '{ type filter hook input priority -10; }'
nft add rule inet qdblock in ip daddr 239.255.76.67 @th,128,32 0x51442f50 numgen inc mod 2 == 0 drop
PIDS=()
for i in 1 2; do
  timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
  PIDS+=("$!")
done
expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/lost-parents" --quiet --no-plot \
  --set "scheduler { parent_references: true }"
for p in "${PIDS[@]}"; do wait "$p" || fail "worker exit $?"; done
nft delete table inet qdblock
[ "$(json_field "$WORK/stdout" parents_repeated)" -gt 0 ] || fail "no parent asked for again: $(cat "$WORK/stdout")"
[ "$(json_field "$WORK/stdout" parents_as_recipes)" -gt 0 ] || fail "no parent sent as a recipe: $(cat "$WORK/stdout")"
[ "$(digest_of "$WORK/lost-parents/checkpoint.pb")" = "$a" ] || fail "the archive with lost parents differs"
PIDS=()
for i in 1 2; do
  timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
  PIDS+=("$!")
done
expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/whole-parents" --quiet --no-plot
for p in "${PIDS[@]}"; do wait "$p" || fail "worker exit $?"; done
[ "$(json_field "$WORK/stdout" parent_bytes)" = 0 ] || fail "parents announced without references: $(cat "$WORK/stdout")"
[ "$(digest_of "$WORK/whole-parents/checkpoint.pb")" = "$a" ] || fail "the archive without parent references differs"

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

# Null workers answering from the candidates' recipes (--null-recipes, the capacity
# benchmark's): nothing rebuilt, no parent held, and the same archive whether the parents
# travel whole or by reference.
recipes_run() {  # recipes_run NAME [qd-master args...]
  local name=$1
  shift
  PIDS=()
  for i in 1 2; do
    timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "r$i" --null-evaluator --null-recipes --exit-on-done \
      2>"$WORK/$name-w$i.err" &
    PIDS+=("$!")
  done
  expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/$name" --quiet --no-plot "$@"
  for p in "${PIDS[@]}"; do wait "$p" || fail "recipe-answering worker exit $?"; done
  [ "$(json_field "$WORK/stdout" evaluations)" = 30000 ] || fail "null-recipes fleet evaluations: $(cat "$WORK/stdout")"
  ! grep -q "parents rebuilt" "$WORK/$name-w1.err" || fail "a recipe-answering worker rebuilt parents: $(tail -1 "$WORK/$name-w1.err")"
}
recipes_run recipes-whole
recipes_run recipes-refs --set "scheduler { parent_references: true }"
[ "$(json_field "$WORK/stdout" parents_as_recipes)" -gt 0 ] || fail "no parent sent as a recipe: $(cat "$WORK/stdout")"
r1=$(digest_of "$WORK/recipes-whole/checkpoint.pb")
[ "$r1" = "$(digest_of "$WORK/recipes-refs/checkpoint.pb")" ] || fail "null-recipes archives differ with parents whole and by reference"
[ "$r1" != "$n1" ] || fail "the null-recipes archive is the genotype-hashing null evaluator's"
expect_exit 2 "$QD_WORKER" --lcm-url "$url" --null-recipes
expect_stderr "--null-recipes needs --null-evaluator"

echo "udpm_fleet: ok (digest $a, $(json_field "$WORK/fleet.json" eval_per_s) eval/s over udpm)"
