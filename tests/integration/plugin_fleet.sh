#!/usr/bin/env bash
# Task plugins in a fleet: a real qd-master and qd-worker processes that load them, in a
# private network namespace. One case per run (plugin_fleet.sh CASE):
#   fleet         the example plugin; the archive is the embedded run's, bit for bit
#   wrong_worker  workers without the plugin, or with another build of it, get no unit and
#                 the master says why; the run completes on the one that has it
#   crash, hang, error
#                 a plugin that aborts, hangs or reports an error on some candidates: the
#                 units holding them are retried elsewhere and quarantined, the workers
#                 restart (crash; hang, after --unit-timeout) or survive (error), and the
#                 run completes with every evaluation counted
#   stop_hung     a worker stopped by SIGTERM while its unit hangs exits with code 3 once
#                 --unit-timeout has passed, instead of waiting for the unit for ever
source "$(dirname "$0")/lib.sh"
case_name=${1:?usage: plugin_fleet.sh fleet|wrong_worker|crash|hang|error|stop_hung}
enter_private_netns "$@"
: "${QD_EXAMPLE_PLUGIN:?}" "${QD_FAULTY_PLUGIN:?}" "${QD_FAULTY_PLUGIN_V2:?}"

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
cfg="$WORK/plugin.pbtxt"

start_worker() {  # start_worker ID [qd-worker args...]
  local id=$1
  shift
  timeout 200 "$QD_WORKER" --lcm-url "$url" --id "$id" --exit-on-done "$@" 2>"$WORK/$id.err" &
  PIDS+=("$!")
}

# restarting_worker ID [qd-worker args...]: a worker restarted after an abnormal exit (a
# crash, exit code 3 after a hung unit), as systemd's Restart=always would; at most 40
# starts of at most 100 s each. Its exit codes go to $WORK/ID.exits. A restart after the run
# ended waits for a master that is gone: the test's SIGTERM ends it with its loop.
restarting_worker() {
  local id=$1
  shift
  (
    child=
    # $! as well: a SIGTERM between a start and `child=$!` must not leave that worker behind.
    trap 'kill ${child:-$!} 2>/dev/null; exit 143' TERM
    for _ in $(seq 1 40); do
      timeout 100 "$QD_WORKER" --lcm-url "$url" --id "$id" --exit-on-done "$@" 2>>"$WORK/$id.err" &
      child=$!
      code=0
      wait "$child" || code=$?
      child=
      [ "$code" -eq 0 ] && exit 0
      echo "$code" >>"$WORK/$id.exits"
    done
    exit 1
  ) &
  PIDS+=("$!")
}

fleet_digest_is_embedded() {  # fleet_digest_is_embedded PLUGIN
  expect_exit 0 "$QD_RUN" "$cfg" --plugin "$1" --workers 2 --out "$WORK/embedded" --quiet
  local a b
  a=$(digest_of "$WORK/fleet/checkpoint.pb" --plugin "$1")
  b=$(digest_of "$WORK/embedded/checkpoint.pb" --plugin "$1")
  [ -n "$a" ] && [ "$a" = "$b" ] || fail "fleet archive $a differs from embedded archive $b"
}

case "$case_name" in
  fleet)
    cat >"$cfg" <<'CFG'
name: "it_plugin"
seed: 3
task { name: "example_rastrigin" plugin { parameters: "dimensions=12 noise=0.5" } }
archive { grid { shape: [16, 16] } }
emitter { map_elites { batch_size: 200 isoline { iso_sigma: 0.05 line_sigma: 0.2 } } }
budget { max_evaluations: 20000 }
CFG
    for i in 1 2; do start_worker "w$i" --plugin "$QD_EXAMPLE_PLUGIN" --quiet; done
    expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --plugin "$QD_EXAMPLE_PLUGIN" --lcm-url "$url" \
      --out "$WORK/fleet" --quiet
    [ "$(json_field "$WORK/stdout" evaluations)" = 20000 ] || fail "fleet evaluations: $(cat "$WORK/stdout")"
    fleet_digest_is_embedded "$QD_EXAMPLE_PLUGIN" ;;

  wrong_worker)
    cat >"$cfg" <<'CFG'
name: "it_plugin_wrong_worker"
seed: 3
task { name: "faulty" plugin { parameters: "fault=none" } }
archive { grid { shape: [10, 10] } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 5000 }
output { progress_period_s: 0.2 }
CFG
    start_worker good --plugin "$QD_FAULTY_PLUGIN"
    start_worker other_build --plugin "$QD_FAULTY_PLUGIN_V2"
    start_worker none
    # Until both wrong workers have been heard, then to the end: the units go to "good".
    "$QD_MASTER" "$cfg" --plugin "$QD_FAULTY_PLUGIN" --lcm-url "$url" --out "$WORK/fleet" \
      >"$WORK/fleet.json" 2>"$WORK/fleet.err" &
    master=$!
    PIDS+=("$master")
    wait_exit "$master"
    [ "$code" = 0 ] || fail "master exit $code: $(cat "$WORK/fleet.err")"
    grep -qF "worker none cannot evaluate this run's task 'faulty@1' (start it with the --plugin that provides it)" \
      "$WORK/fleet.err" || fail "no warning about worker none: $(cat "$WORK/fleet.err")"
    grep -qF "worker other_build cannot evaluate this run's task 'faulty@1' (it has 'faulty@2'" "$WORK/fleet.err" \
      || fail "no warning about worker other_build: $(cat "$WORK/fleet.err")"
    grep -qF "without this run's task: no units)" "$WORK/fleet.err" || fail "no progress note: $(cat "$WORK/fleet.err")"
    [ "$(json_field "$WORK/fleet.json" evaluations)" = 5000 ] || fail "evaluations: $(cat "$WORK/fleet.json")"
    [ "$(json_field "$WORK/fleet.json" quarantined)" = 0 ] || fail "units quarantined: $(cat "$WORK/fleet.json")"
    wait_pids 10 "${PIDS[@]}"
    for w in other_build none; do
      grep -q "qd-worker $w: 0 units, 0 evaluations" "$WORK/$w.err" || fail "worker $w evaluated: $(cat "$WORK/$w.err")"
    done
    fleet_digest_is_embedded "$QD_FAULTY_PLUGIN" ;;

  crash | hang | error)
    # every=2000: a few candidates of the 6,000 have a seed the fault strikes (the test below
    # checks that some did).
    cat >"$cfg" <<CFG
name: "it_plugin_$case_name"
seed: 5
task { name: "faulty" plugin { parameters: "fault=$case_name every=2000" } }
archive { grid { shape: [10, 10] } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 6000 }
scheduler { unit_size: 20 worker_timeout_s: 1.2 }
CFG
    for i in 1 2 3; do
      restarting_worker "w$i" --plugin "$QD_FAULTY_PLUGIN" --unit-timeout 1 --heartbeat 0.25
    done
    expect_exit 0 timeout 150 "$QD_MASTER" "$cfg" --plugin "$QD_FAULTY_PLUGIN" --lcm-url "$url" \
      --out "$WORK/fleet" --quiet
    cp "$WORK/stdout" "$WORK/fleet.json"
    [ "$(json_field "$WORK/fleet.json" evaluations)" = 6000 ] || fail "evaluations: $(cat "$WORK/fleet.json")"
    quarantined=$(json_field "$WORK/fleet.json" quarantined)
    [ "$quarantined" -gt 0 ] || fail "no candidate quarantined: $(cat "$WORK/fleet.json")"
    wait_pids 5 "${PIDS[@]}"
    exits=$({ cat "$WORK"/w*.exits 2>/dev/null || true; } | sort | uniq -c | tr '\n' ' ')
    case $case_name in
      crash) [[ $exits == *" 134 "* ]] || fail "no worker aborted and restarted (exits: $exits)" ;;
      hang)
        [[ $exits == *" 3 "* ]] || fail "no worker left a hung unit (exits: $exits)"
        grep -qF "more than --unit-timeout" "$WORK"/w*.err || fail "no hung-unit message" ;;
      error)
        [ -z "$exits" ] || fail "workers exited abnormally: $exits"
        grep -qF "the simulator refused candidate" "$WORK"/w*.err || fail "no task error in the workers' logs" ;;
    esac
    echo "plugin_fleet/$case_name: $quarantined candidates quarantined, worker exits: ${exits:-none}" ;;

  stop_hung)
    cat >"$cfg" <<CFG
name: "it_plugin_stop_hung"
seed: 5
task { name: "faulty" plugin { parameters: "fault=hang every=1 mark=$WORK/hung" } }
archive { grid { shape: [10, 10] } }
emitter { map_elites { batch_size: 20 } }
budget { max_evaluations: 100 }
CFG
    "$QD_WORKER" --lcm-url "$url" --id w1 --plugin "$QD_FAULTY_PLUGIN" --unit-timeout 3 2>"$WORK/w1.err" &
    worker=$!
    PIDS+=("$worker")
    "$QD_MASTER" "$cfg" --plugin "$QD_FAULTY_PLUGIN" --lcm-url "$url" --out "$WORK/fleet" --quiet \
      >"$WORK/fleet.json" 2>"$WORK/fleet.err" &
    PIDS+=("$!")
    deadline=$(deadline_after 30)
    phase "waiting for the worker's unit to reach the plugin"
    while before "$deadline" && [ ! -e "$WORK/hung" ]; do sleep 0.1; done
    [ -e "$WORK/hung" ] || fail "the worker's unit never reached the plugin: $(cat "$WORK/w1.err")"
    start=$(date +%s%N)
    kill -TERM "$worker"
    wait_exit "$worker"
    elapsed_ms=$((($(date +%s%N) - start) / 1000000))
    [ "$code" = 3 ] || fail "the stopped worker exited $code, not 3: $(cat "$WORK/w1.err")"
    grep -qF "more than --unit-timeout" "$WORK/w1.err" || fail "no hung-unit message: $(cat "$WORK/w1.err")"
    # At most the 3 s of --unit-timeout after the unit began, plus the watchdog's period.
    [ "$elapsed_ms" -lt 8000 ] || fail "the stopped worker took $elapsed_ms ms to exit"
    echo "plugin_fleet/stop_hung: exit 3 after $elapsed_ms ms" ;;

  *) fail "unknown case $case_name" ;;
esac
echo "plugin_fleet/$case_name: ok"
