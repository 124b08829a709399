#!/usr/bin/env bash
# The Java wire types in qdwire.jar decode every message type the way lcm-spy does (type by
# fingerprint from lcm-spy's type database, which scans the CLASSPATH; fields by
# reflection), including a message carrying an HMAC tag. Also: qd-log and qd-top read the
# same sample log. Skipped (77) where no JDK or lcm.jar was found at configure time.
source "$(dirname "$0")/../integration/lib.sh"
source "$(dirname "$0")/tools_lib.sh"

expect_exit 0 "$QD_WIRE_SAMPLE" "$WORK/sample.lcmlog"

# The C++ readers first (they need no JDK).
expect_exit 0 "$QD_LOG" "$WORK/sample.lcmlog" --strict
grep -q "^decoded: 17 of 17 (1 with HMAC tag)$" "$WORK/stdout" || fail "qd-log on the sample: $(cat "$WORK/stdout")"
expect_exit 0 "$QD_TOP" --log "$WORK/sample.lcmlog"
for want in "experiment sample_run" "evaluations 2,600 / 10,000" "7  result from another run or epoch" "hostA" "hostB"; do
  grep -qF -- "$want" "$WORK/stdout" || fail "qd-top --log lacks '$want': $(cat "$WORK/stdout")"
done

[ -n "${QD_WIRE_JAR:-}" ] && [ -f "$QD_WIRE_JAR" ] || skip "no qdwire.jar (needs a JDK and liblcm-java at configure time)"
[ -x "${QD_JAVAC:-}" ] && [ -x "${QD_JAVA:-}" ] && [ -f "${QD_LCM_JAR:-}" ] || skip "no javac/java/lcm.jar"
# lcm-spy's classes reference jchart2d; with it on the path the type scan is quiet.
chart="$(dirname "$QD_LCM_JAR")/jchart2d.jar"
[ -f "$chart" ] && QD_LCM_JAR="$QD_LCM_JAR:$chart"
mkdir -p "$WORK/classes"
"$QD_JAVAC" -nowarn -cp "$QD_LCM_JAR:$QD_WIRE_JAR" -d "$WORK/classes" "$QD_TOOLS_TEST_DIR/WireDecode.java" \
  || fail "javac WireDecode.java"
# CLASSPATH, not -cp: lcm-spy finds its types through $CLASSPATH, as deploy/lcm-spy.sh sets it.
CLASSPATH="$QD_LCM_JAR:$QD_WIRE_JAR:$WORK/classes" "$QD_JAVA" WireDecode "$WORK/sample.lcmlog" >"$WORK/java.txt" 2>&1 \
  || fail "Java decoding: $(cat "$WORK/java.txt")"
out="$WORK/java.txt"
grep -q "^events 17 decoded 17 unknown 0 failed 0 types 13$" "$out" || fail "Java summary: $(tail -3 "$out")"
grep -q "^Found 13 LCM types" "$out" || fail "lcm-spy's type database did not find the 13 types"
for want in "QD/STATUS qdwire.master_status_t" "QD/HEARTBEAT qdwire.worker_heartbeat_t" "QD/REQUEST qdwire.work_request_t" \
            "QD/WORK/w1 qdwire.eval_batch_t" "QD/RESULT qdwire.eval_result_t" "QD/TRAJECTORY qdwire.trajectory_chunk_t" "QD/LEARNER qdwire.learner_chunk_t" "QD/VARIATION/w1 qdwire.variation_unit_t" "QD/VARIATION_RESULT qdwire.variation_result_t" "missing_first = [4000]" \
            "QD/PARENTS qdwire.parent_genotypes_t" "elite = [17, 18]" "QD/AGENT/w1 qdwire.agent_blob_t" "QD/TRAIN/w1 qdwire.train_unit_t" "QD/TRAIN_RESULT qdwire.train_result_t" "steps = 5000" "parent_elite = [17]" "partner_index = [-1, 1]" "missing_parents = [17]" \
            "steps = [1, 0]" "values = [0.5, -0.5, 1.0, 2.0, ... (10)]" \
            'host = "hostA"' "pid = 4242" "busy_seconds = 1.0" 'experiment = "sample_run"' \
            'reject_reasons = ["malformed result", "result from another run or epoch"]' "reject_counts = [2, 7]" \
            "bases = [0.25, 0.5, 0.75]" "noise_key = [0, 99]" "base_index = [0, 0]" "episode_seeds = [11, 12]" "valid = [true, false]" \
            "fitness = [-0.5, -0.25]" "coverage = 42.5"; do
  grep -qF -- "$want" "$out" || fail "Java decode lacks '$want': $(cat "$out")"
done
# Without qdwire.jar on the CLASSPATH, lcm-spy's database finds none of the types.
if CLASSPATH="$QD_LCM_JAR:$WORK/classes" "$QD_JAVA" WireDecode "$WORK/sample.lcmlog" >"$WORK/nojar.txt" 2>&1; then
  fail "decoded without the jar?"
fi
grep -q "unknown 17" "$WORK/nojar.txt" || fail "without the jar: $(tail -2 "$WORK/nojar.txt")"
# lcm-spy itself, started by deploy/lcm-spy.sh on a virtual display where Xvfb exists: it
# must find the thirteen types on the CLASSPATH the script sets.
spy_note=""
if command -v Xvfb >/dev/null && [ -f "$(dirname "${QD_LCM_JAR%%:*}")/jchart2d.jar" ]; then
  Xvfb -displayfd 3 -nolisten tcp 3>"$WORK/display" 2>/dev/null &
  xvfb=$!
  PIDS+=("$xvfb")
  for _ in $(seq 1 50); do [ -s "$WORK/display" ] && break; sleep 0.1; done
  [ -s "$WORK/display" ] || fail "Xvfb did not start"
  DISPLAY=":$(cat "$WORK/display")" QD_WIRE_JAR="$QD_WIRE_JAR" QD_JAVA_DIR="$(dirname "${QD_LCM_JAR%%:*}")" \
    bash "$QD_SOURCE_DIR/deploy/lcm-spy.sh" 'memq://' >"$WORK/spy.txt" 2>&1 &
  spy=$!
  PIDS+=("$spy")
  for _ in $(seq 1 150); do grep -q "^Found 13 LCM types" "$WORK/spy.txt" && break; sleep 0.1; done
  kill "$spy" "$xvfb" 2>/dev/null || true
  wait "$spy" "$xvfb" 2>/dev/null || true
  forget_pids "$spy" "$xvfb"  # ended by this test: lcm-spy and Xvfb exit 1 on SIGTERM
  grep -q "^Found 13 LCM types" "$WORK/spy.txt" || fail "lcm-spy under Xvfb: $(grep -v '^ClassDiscoverer\|^  ' "$WORK/spy.txt" | tail -5)"
  spy_note=", lcm-spy under Xvfb found the 13 types"
fi
echo "java_wire: ok (13 types, 17 messages, one with an HMAC tag, decoded as lcm-spy decodes them$spy_note)"
# Reported as skipped (which deploy/test.sh refuses unless told), never as passed.
[ -n "$spy_note" ] || skip "no Xvfb or jchart2d.jar (xvfb, libjchart2d-java): lcm-spy itself was not started"
