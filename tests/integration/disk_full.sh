#!/usr/bin/env bash
# A run whose disk fills up or is read-only, one case per run (disk_full.sh CASE), in a
# private mount namespace with a small tmpfs: the run never reports success with a damaged
# file, stops cleanly with its last checkpoint when the disk stays full, and resumes to the
# archive of an uninterrupted run once there is room again.
source "$(dirname "$0")/lib.sh"
case_name=${1:?usage: disk_full.sh CASE}
enter_private_mountns "$@"

disk="$WORK/disk"
mkdir -p "$disk"
mount -t tmpfs -o size=4m tmpfs "$disk"

cfg="$WORK/disk.pbtxt"
# Enough evaluations for the run to outlast the fault at this build's speed (a sanitized
# build evaluates several times slower: QD_TIME_SCALE).
budget=$((1500000 / QD_TIME_SCALE))
cat >"$cfg" <<CFG
name: "disk"
seed: 5
task { name: "arm" arm { dof: 20 } }
archive { grid { shape: [32, 32] } }
emitter { map_elites { batch_size: 100 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: $budget }
output { checkpoint_every: 50 progress_period_s: 0.2 }
CFG
run="$disk/run"

fill_disk() { dd if=/dev/zero of="$disk/filler" bs=64k status=none 2>/dev/null || true; }

start_run() {  # start_run [qd-run args...]: in the background, pid in $pid
  "$QD_RUN" "$cfg" --workers 1 --out "$run" --no-plot "$@" >"$WORK/run.json" 2>"$WORK/run.err" &
  pid=$!
  PIDS+=("$pid")
}

# The run is whole: one metrics row per generation, in order, and the archive of a run that
# never met a full disk.
check_whole() {
  local gens
  gens=$("$QD_ARCHIVE" info "$run/checkpoint.pb" | sed -n 's/^generation: //p')
  [ "$(rows "$run/metrics.csv")" = "$gens" ] || fail "metrics.csv has $(rows "$run/metrics.csv") rows for $gens generations"
  awk -F, 'NR > 1 && $1 != NR - 1 { exit 1 }' "$run/metrics.csv" || fail "metrics.csv rows out of order"
  "$QD_ARCHIVE" curves "$run/metrics.csv" --out "$WORK/curves.png" >/dev/null || fail "curves refused metrics.csv"
  "$QD_RUN" "$cfg" --workers 2 --out "$WORK/reference" --quiet --no-plot >/dev/null
  [ "$(digest_of "$run/checkpoint.pb")" = "$(digest_of "$WORK/reference/checkpoint.pb")" ] \
    || fail "the archive differs from a run that never met a full disk"
}

# Once there is room again, the same command with --continue completes the run.
continue_run() {
  rm -f "$disk/filler"
  expect_exit 0 "$QD_RUN" "$cfg" --workers 1 --out "$run" --no-plot --quiet --continue
  grep -q '"completed":true' "$WORK/stdout" || fail "continued run incomplete: $(cat "$WORK/stdout")"
}

case "$case_name" in
  brief)  # full for a second and a half: retried, nothing lost, success
    start_run
    wait_rows "$run/metrics.csv" 50
    fill_disk
    wait_text "$WORK/run.err" "No space left on device (retrying" 10
    sleep 1.5
    rm -f "$disk/filler"
    wait_exit "$pid"
    [ "$code" = 0 ] || fail "exit $code: $(tail -c 2000 "$WORK/run.err")"
    grep -q '"completed":true,"error":null' "$WORK/run.json" || fail "not completed: $(cat "$WORK/run.json")"
    check_whole ;;

  persistent)  # stays full: the run stops with its checkpoint, exit 1, the error in the JSON
    start_run --quiet
    wait_rows "$run/metrics.csv" 50
    fill_disk
    wait_exit "$pid"
    [ "$code" = 1 ] || fail "exit $code, want 1: $(tail -c 2000 "$WORK/run.err")"
    grep -q '"completed":false,"error":"cannot write' "$WORK/run.json" || fail "no error in the JSON: $(cat "$WORK/run.json")"
    grep -q "No space left on device; the run stopped at generation" "$WORK/run.err" || fail "stderr: $(cat "$WORK/run.err")"
    grep -q -- "--continue" "$WORK/run.err" || fail "stderr does not say how to resume: $(cat "$WORK/run.err")"
    "$QD_ARCHIVE" info "$run/checkpoint.pb" >/dev/null || fail "the checkpoint was damaged"
    continue_run
    check_whole ;;

  sigterm)  # SIGTERM while the disk is full: one try, then the JSON line with the error
    start_run
    wait_rows "$run/metrics.csv" 50
    fill_disk
    wait_text "$WORK/run.err" "No space left on device (retrying" 10
    kill -TERM "$pid"
    wait_exit "$pid"
    [ "$code" = 1 ] || fail "exit $code, want 1: $(tail -c 2000 "$WORK/run.err")"
    grep -q '"completed":false,"error":"cannot write' "$WORK/run.json" || fail "no JSON line with the error: $(cat "$WORK/run.json")"
    continue_run
    check_whole ;;

  read_only)  # an --out that cannot be written: exit 2 naming the path, before any work
    mount -o remount,ro "$disk"
    expect_exit 2 "$QD_RUN" "$cfg" --out "$disk/run" --quiet
    expect_stderr "$disk"
    expect_stderr "Read-only file system" ;;

  *) fail "unknown case $case_name" ;;
esac
echo "disk_full/$case_name: ok"
