#!/usr/bin/env bash
# Python tasks in a fleet: a real qd-master and Python worker processes (python3 -m qdfleet
# serve) over udpm, in a private network namespace. One case per run (python_fleet.sh CASE):
#   fleet    two Python workers and a qd-worker that does not serve the task: the qd-worker
#            gets no unit and the master says why; the archive is the embedded run's
#            (python3 -m qdfleet run), bit for bit
#   raising  a function that raises on some units: they are retried and quarantined, the
#            workers survive and the run completes with every evaluation counted
#   errors   bad functions and input: exit code 2 at start-up, naming the problem
source "$(dirname "$0")/lib.sh"
case_name=${1:?usage: python_fleet.sh fleet|raising|errors}
enter_private_netns "$@"
: "${QD_PYTHON:?}" "${QD_PYTHON_PATH:?}"
export PYTHONPATH=$QD_PYTHON_PATH
tasks="$QD_SOURCE_DIR/tests/python/sdk_tasks.py"

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
cfg="$WORK/python.pbtxt"
cat >"$cfg" <<CFG
name: "it_python_$case_name"
seed: 11
task { name: "sdk_sphere" external { genotype_dim: 6 genotype_lower: -5 genotype_upper: 5
       descriptor_lower: [0, 0] descriptor_upper: [1, 1] } }
archive { grid { shape: [12, 12] } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 8000 }
scheduler { unit_size: 25 }
output { progress_period_s: 0.2 }
CFG

start_python_worker() {  # start_python_worker ID FUNCTION [serve args...]
  local id=$1 function=$2
  shift 2
  timeout 200 "$QD_PYTHON" -m qdfleet serve "$tasks:$function" --task sdk_sphere --lcm-url "$url" --id "$id" \
    --exit-on-done --threads 2 "$@" 2>"$WORK/$id.err" &
  PIDS+=("$!")
}

case "$case_name" in
  fleet)
    start_python_worker py1 sphere
    start_python_worker py2 sphere
    timeout 200 "$QD_WORKER" --lcm-url "$url" --id cpp --exit-on-done 2>"$WORK/cpp.err" &
    PIDS+=("$!")
    "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/fleet" >"$WORK/fleet.json" 2>"$WORK/fleet.err" &
    master=$!
    PIDS+=("$master")
    wait_exit "$master"
    [ "$code" = 0 ] || fail "master exit $code: $(cat "$WORK/fleet.err")"
    [ "$(json_field "$WORK/fleet.json" evaluations)" = 8000 ] || fail "evaluations: $(cat "$WORK/fleet.json")"
    grep -qF "worker cpp cannot evaluate this run's task 'sdk_sphere@1' (an external task: serve it with qdfleet.serve)" \
      "$WORK/fleet.err" || fail "no warning about worker cpp: $(cat "$WORK/fleet.err")"
    wait_pids 10 "${PIDS[@]}"
    grep -q "qd-worker cpp: 0 units, 0 evaluations" "$WORK/cpp.err" || fail "worker cpp evaluated: $(cat "$WORK/cpp.err")"
    # Every evaluation was a Python worker's (one may have joined after the other took it all).
    evaluated=$(sed -n 's/^qd-worker py[12]: [0-9]* units, \([0-9]*\) evaluations.*/\1/p' "$WORK"/py1.err "$WORK"/py2.err |
      awk '{ s += $1 } END { print s + 0 }')
    [ "$evaluated" -ge 8000 ] || fail "the Python workers evaluated $evaluated: $(cat "$WORK"/py*.err)"
    expect_exit 0 "$QD_PYTHON" -m qdfleet run "$cfg" "$tasks:sphere" --workers 2 --out "$WORK/embedded" --quiet --no-plot
    a=$(digest_of "$WORK/fleet/checkpoint.pb")
    b=$(digest_of "$WORK/embedded/checkpoint.pb")
    [ -n "$a" ] && [ "$a" = "$b" ] || fail "fleet archive $a differs from embedded archive $b"
    echo "python_fleet/fleet: state digest $a, the embedded run's"
    # The fleet's run goes on embedded from its checkpoint (no CONFIG: the checkpoint's).
    expect_exit 0 "$QD_PYTHON" -m qdfleet run --resume "$WORK/fleet/checkpoint.pb" "$tasks:sphere" \
      --set 'budget { max_evaluations: 9000 }' --quiet --no-plot
    [ "$(json_field "$WORK/stdout" evaluations)" = 9000 ] || fail "resumed: $(cat "$WORK/stdout")" ;;

  raising)
    for i in 1 2 3; do start_python_worker "py$i" refuses_some; done
    expect_exit 0 timeout 150 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/fleet" --quiet
    cp "$WORK/stdout" "$WORK/fleet.json"
    [ "$(json_field "$WORK/fleet.json" evaluations)" = 8000 ] || fail "evaluations: $(cat "$WORK/fleet.json")"
    quarantined=$(json_field "$WORK/fleet.json" quarantined)
    [ "$quarantined" -gt 0 ] || fail "no candidate quarantined: $(cat "$WORK/fleet.json")"
    wait_pids 10 "${PIDS[@]}"
    grep -qF "the Python function raised RuntimeError: the simulator refused a candidate beyond 4.6" "$WORK"/py*.err \
      || fail "no task error in the workers' logs: $(cat "$WORK"/py*.err)"
    for w in py1 py2 py3; do
      grep -q "qd-worker $w: [0-9]* units" "$WORK/$w.err" || fail "worker $w did not end cleanly: $(cat "$WORK/$w.err")"
    done
    echo "python_fleet/raising: $quarantined candidates quarantined" ;;

  errors)
    expect_exit 2 "$QD_PYTHON" -m qdfleet run "$cfg" "$tasks:flat_descriptors" --out "$WORK/bad"
    grep -qF "the evaluation fails on 4 genotypes from its initial range: descriptors has shape (4,), expected (4, 2)" \
      "$WORK/stderr" || fail "wrong-shape message: $(cat "$WORK/stderr")"
    [ ! -e "$WORK/bad" ] || fail "a refused run made its output directory"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$tasks:string_valid" --config "$cfg" --lcm-url "$url"
    grep -qF "valid has dtype <U3; it must hold booleans" "$WORK/stderr" || fail "dtype message: $(cat "$WORK/stderr")"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$tasks:sphere" --config "$cfg" --task other --lcm-url "$url"
    grep -qF "is not the config's task 'sdk_sphere@1'" "$WORK/stderr" || fail "task mismatch: $(cat "$WORK/stderr")"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$WORK/missing.py:f" --task sdk_sphere
    grep -qF "missing.py': no such file" "$WORK/stderr" || fail "missing file: $(cat "$WORK/stderr")"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$tasks:no_such_function" --task sdk_sphere
    grep -qF "has no function 'no_such_function'" "$WORK/stderr" || fail "missing function: $(cat "$WORK/stderr")"
    printf 'def evaluate(x:\n' >"$WORK/broken.py"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$WORK/broken.py:evaluate" --task sdk_sphere
    grep -qF "cannot load '$WORK/broken.py': SyntaxError" "$WORK/stderr" || fail "syntax error: $(cat "$WORK/stderr")"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$tasks:sphere"
    grep -qF "name the task" "$WORK/stderr" || fail "no task: $(cat "$WORK/stderr")"
    expect_exit 2 "$QD_PYTHON" -m qdfleet serve "$tasks:sphere" --task sdk_sphere --no-such-option
    grep -qF "unknown option --no-such-option" "$WORK/stderr" || fail "unknown option: $(cat "$WORK/stderr")"
    # The C++ programs cannot evaluate it, and say so.
    expect_exit 2 "$QD_RUN" "$cfg" --out "$WORK/cpp"
    grep -qF "task 'sdk_sphere@1' is external: it is evaluated by the programs that serve it (qdfleet.serve in Python)" \
      "$WORK/stderr" || fail "qd-run message: $(cat "$WORK/stderr")"
    expect_exit 2 "$QD_PYTHON" -m qdfleet
    grep -qF "python3 -m qdfleet serve FUNCTION" "$WORK/stderr" || fail "no usage: $(cat "$WORK/stderr")" ;;

  *) fail "unknown case $case_name" ;;
esac
echo "python_fleet/$case_name: ok"
