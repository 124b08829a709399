#!/usr/bin/env bash
# Recording a run: lcm-logger -c 'QD/.*' records a real qd-master + 2 qd-worker run over udpm
# (private network namespace) while qd-top watches it live; qd-log decodes the recording
# with the fleet's own types, qd-top renders a frame from it, lcm-logplayer replays it onto
# another URL where a second lcm-logger records the same messages again, and, where a JDK
# and the wire jar exist, the recording decodes in Java as lcm-spy decodes it.
source "$(dirname "$0")/../integration/lib.sh"
source "$(dirname "$0")/tools_lib.sh"
[ -n "${QD_LCM_LOGGER:-}" ] && [ -x "$QD_LCM_LOGGER" ] || skip "lcm-logger not found (Debian: liblcm-bin)"
[ -n "${QD_LCM_LOGPLAYER:-}" ] && [ -x "$QD_LCM_LOGPLAYER" ] || skip "lcm-logplayer not found (Debian: liblcm-bin)"
enter_private_netns "$@"

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
replay_url="udpm://239.255.76.68:7668?ttl=0&recv_buf_size=4194304"
cat >"$WORK/run.pbtxt" <<'CFG'
name: "it_record"
seed: 21
task { name: "arm" arm { dof: 20 } }
archive { cvt { cells: 128 samples: 4000 } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 6000 }
scheduler { unit_size: 25 }
output { status_period_s: 0.2 }
CFG

"$QD_LCM_LOGGER" --lcm-url "$url" -c 'QD/.*' -q -f "$WORK/run.lcmlog" &
logger=$!
PIDS+=("$logger")
timeout 60 "$QD_TOP" --lcm-url "$url" --interval 0.25 --exit-on-done --plain >"$WORK/top_live.txt" &
top=$!
PIDS+=("$top")
wait_subscribed 239.255.76.67 2  # logger and qd-top listen before the first message
for i in 1 2; do
  timeout 60 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "w$i" --exit-on-done --quiet &
  PIDS+=("$!")
done
# --shared-group-only: the work units too go on the shared group, where the logger hears
# them (deploy/OPERATIONS.md, "Recording").
expect_exit 0 timeout 60 "$QD_MASTER" "$WORK/run.pbtxt" --lcm-url "$url" --out "$WORK/out" --quiet --no-plot \
  --shared-group-only
[ "$(json_field "$WORK/stdout" evaluations)" = 6000 ] || fail "run: $(cat "$WORK/stdout")"
wait_gone "$top" 5 || fail "qd-top --exit-on-done did not exit after the run"
for p in "${PIDS[@]}"; do [ "$p" = "$logger" ] || wait_gone "$p" 5 || fail "a worker did not leave"; done
wait_settled "$WORK/run.lcmlog"  # master and workers are gone: nothing more will come
stop_pid "$logger"

# qd-log: every message decodes, every channel is there.
expect_exit 0 "$QD_LOG" "$WORK/run.lcmlog" --strict --status
cp "$WORK/stdout" "$WORK/log.txt"
grep -q "^undecoded: 0$" "$WORK/log.txt" || fail "undecoded messages: $(cat "$WORK/log.txt")"
for ch in QD/STATUS QD/HEARTBEAT QD/REQUEST QD/RESULT QD/WORK/w1 QD/WORK/w2; do
  n=$(channel_count "$WORK/log.txt" "$ch")
  [ -n "$n" ] && [ "$n" -gt 0 ] || fail "channel $ch missing from the recording: $(cat "$WORK/log.txt")"
done
awk '$1 == "QD/STATUS" && $2 != "master_status_t" { exit 1 }' "$WORK/log.txt" || fail "STATUS type"
awk '$1 == "QD/RESULT" && $2 != "eval_result_t" { exit 1 }' "$WORK/log.txt" || fail "RESULT type"
grep -E '^[0-9.]+ +[0-9]+ +6000 .* yes$' "$WORK/log.txt" >/dev/null || fail "no final STATUS (6000, done) in --status"
expect_exit 0 "$QD_LOG" "$WORK/run.lcmlog" --channel 'QD/WORK/.*'
grep -q "skipped: " "$WORK/stdout" || fail "--channel did not filter"
[ -z "$(channel_count "$WORK/stdout" QD/STATUS)" ] || fail "--channel kept STATUS"

# qd-top: live frames during the run, and a frame from the recording.
grep -q "\[completed\]" "$WORK/top_live.txt" || fail "live qd-top never showed the run done: $(tail -20 "$WORK/top_live.txt")"
grep -Eq '^  w1 ' "$WORK/top_live.txt" && grep -Eq '^  w2 ' "$WORK/top_live.txt" || fail "live qd-top lacks workers"
expect_exit 0 "$QD_TOP" --log "$WORK/run.lcmlog"
cp "$WORK/stdout" "$WORK/top_log.txt"
for want in "experiment it_record" "[completed]" "evaluations 6,000 / 6,000" "workers: 2 heard from" " 0 undecoded"; do
  grep -qF -- "$want" "$WORK/top_log.txt" || fail "qd-top --log frame lacks '$want': $(cat "$WORK/top_log.txt")"
done

# Replay with lcm-logplayer onto another URL, recorded again. The whole run: every channel
# comes back and decodes (over udpm the player loses part of the densest bursts of WORK and
# RESULT traffic, so their counts are not compared). The low-rate channels alone: exactly
# the recorded messages.
replay() {  # replay OUT.lcmlog [lcm-logplayer options]
  local out=$1
  shift
  "$QD_LCM_LOGGER" --lcm-url "$replay_url" -c 'QD/.*' -q -f "$out" &
  local lg=$!
  PIDS+=("$lg")
  wait_subscribed 239.255.76.68 1
  timeout 60 "$QD_LCM_LOGPLAYER" --lcm-url "$replay_url" "$@" "$WORK/run.lcmlog" >/dev/null 2>&1 \
    || fail "lcm-logplayer failed"
  wait_settled "$out"  # the player has exited: what the logger has not got is lost
  stop_pid "$lg"
}
replay "$WORK/replay.lcmlog"
expect_exit 0 "$QD_LOG" "$WORK/replay.lcmlog" --strict
cp "$WORK/stdout" "$WORK/replay.txt"
for ch in QD/STATUS QD/HEARTBEAT QD/REQUEST QD/RESULT QD/WORK/w1 QD/WORK/w2; do
  n=$(channel_count "$WORK/replay.txt" "$ch")
  [ -n "$n" ] && [ "$n" -gt 0 ] || fail "replay lacks $ch: $(cat "$WORK/replay.txt")"
done
replay "$WORK/replay_status.lcmlog" -e 'QD/(STATUS|HEARTBEAT)'
expect_exit 0 "$QD_LOG" "$WORK/replay_status.lcmlog" --strict
cp "$WORK/stdout" "$WORK/replay_status.txt"
for ch in QD/STATUS QD/HEARTBEAT; do
  a=$(channel_count "$WORK/log.txt" "$ch")
  b=$(channel_count "$WORK/replay_status.txt" "$ch")
  [ "$a" = "$b" ] || fail "replay of $ch: $b messages, recorded $a"
done
[ -z "$(channel_count "$WORK/replay_status.txt" QD/RESULT)" ] || fail "lcm-logplayer -e did not filter"
replayed=$(sed -n 's/^events: \([0-9]*\).*/\1/p' "$WORK/replay.txt")

# Java, as lcm-spy decodes: every recorded message.
if [ -n "${QD_WIRE_JAR:-}" ] && [ -f "$QD_WIRE_JAR" ] && [ -x "${QD_JAVAC:-}" ]; then
  chart="$(dirname "$QD_LCM_JAR")/jchart2d.jar"
  [ -f "$chart" ] && QD_LCM_JAR="$QD_LCM_JAR:$chart"
  mkdir -p "$WORK/classes"
  "$QD_JAVAC" -nowarn -cp "$QD_LCM_JAR:$QD_WIRE_JAR" -d "$WORK/classes" "$QD_TOOLS_TEST_DIR/WireDecode.java"
  CLASSPATH="$QD_LCM_JAR:$QD_WIRE_JAR:$WORK/classes" "$QD_JAVA" WireDecode "$WORK/run.lcmlog" >"$WORK/java.txt" 2>&1 \
    || fail "Java decoding of the recording: $(tail -5 "$WORK/java.txt")"
  grep -q " unknown 0 failed 0 types 5$" "$WORK/java.txt" || fail "Java: $(tail -3 "$WORK/java.txt")"
  java_note=", Java: $(tail -1 "$WORK/java.txt")"
fi
echo "lcm_log: ok ($(sed -n 's/^events: \([0-9]*\).*/\1/p' "$WORK/log.txt") messages recorded and decoded, $replayed replayed${java_note:-})"
