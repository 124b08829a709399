#!/usr/bin/env bash
# What an operator does by mistake, one case per run (operator.sh CASE), with the real
# programs and the shipped defaults: re-running a command, stopping and resuming, two
# processes on one directory, damaged or corrected checkpoints, fleets whose keys, ids,
# prefixes or masters do not fit together. None may lose data or stall silently.
source "$(dirname "$0")/lib.sh"
case_name=${1:?usage: operator.sh CASE}
case "$case_name" in
  fleet_* | interrupted_master) enter_private_netns "$@" ;;
esac

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
cfg="$WORK/op.pbtxt"
cat >"$cfg" <<'CFG'
name: "op"
seed: 11
task { name: "arm" arm { dof: 20 } }
archive { grid { shape: [32, 32] } }
emitter { map_elites { batch_size: 100 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 30000 }
output { checkpoint_every: 5 progress_period_s: 0.2 }
CFG

# The digest of an uninterrupted run of $cfg, for comparison.
reference_digest() {
  "$QD_RUN" "$cfg" --workers 2 --out "$WORK/reference" --quiet --no-plot >/dev/null
  digest_of "$WORK/reference/checkpoint.pb"
}

# The metrics.csv of a complete run: one row per generation, in order; curves accept it.
check_metrics() {
  local dir=$1 gens
  gens=$("$QD_ARCHIVE" info "$dir/checkpoint.pb" | sed -n 's/^generation: //p')
  [ "$(rows "$dir/metrics.csv")" = "$gens" ] || fail "$dir/metrics.csv has $(rows "$dir/metrics.csv") rows for $gens generations"
  awk -F, 'NR > 1 && $1 != NR - 1 { exit 1 }' "$dir/metrics.csv" || fail "$dir/metrics.csv rows out of order"
  "$QD_ARCHIVE" curves "$dir/metrics.csv" --out "$WORK/curves.png" >/dev/null || fail "curves refused $dir/metrics.csv"
}

start_worker() {  # start_worker ID [qd-worker args...]
  local id=$1
  shift
  "$QD_WORKER" --lcm-url "$url" --id "$id" --exit-on-done "$@" 2>"$WORK/$id.err" &
  PIDS+=("$!")
  eval "pid_$id=$!"
}

start_master() {  # start_master NAME [qd-master args...]
  local name=$1
  shift
  "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/$name" "$@" >"$WORK/$name.json" 2>"$WORK/$name.err" &
  PIDS+=("$!")
  eval "pid_$name=$!"
}

case "$case_name" in
  rerun)  # the same command again: refused, nothing touched; --continue and --overwrite
    expect_exit 0 "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot
    want=$(digest_of "$WORK/run/checkpoint.pb")
    before=$(md5sum "$WORK/run/checkpoint.pb" "$WORK/run/metrics.csv")
    expect_exit 2 "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot
    expect_stderr "holds a run"
    expect_stderr "--continue"
    expect_stderr "--overwrite"
    [ "$(md5sum "$WORK/run/checkpoint.pb" "$WORK/run/metrics.csv")" = "$before" ] || fail "the refused run changed the files"
    # A larger budget continues the finished run where it stopped.
    expect_exit 0 "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot --continue --set 'budget { max_evaluations: 40000 }'
    "$QD_ARCHIVE" info "$WORK/run/checkpoint.pb" | grep -q "^evaluations: 40000$" || fail "--continue did not go on"
    "$QD_ARCHIVE" info "$WORK/run/checkpoint.pb" | grep -q "^epoch: 1$" || fail "--continue did not resume"
    check_metrics "$WORK/run"
    # --overwrite starts over: the run of the first command again.
    expect_exit 0 "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot --overwrite
    [ "$(digest_of "$WORK/run/checkpoint.pb")" = "$want" ] || fail "--overwrite did not start a fresh run"
    "$QD_ARCHIVE" info "$WORK/run/checkpoint.pb" | grep -q "^epoch: 0$" || fail "--overwrite resumed"
    expect_exit 2 "$QD_RUN" --resume "$WORK/run/checkpoint.pb" --overwrite --quiet
    expect_stderr "--overwrite starts a new run" ;;

  stop_continue)  # SIGTERM mid-run, then the same command with --continue
    want=$(reference_digest)
    "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot --continue >"$WORK/part.json" 2>"$WORK/part.err" &
    pid=$!
    PIDS+=("$pid")
    wait_rows "$WORK/run/metrics.csv" 40
    kill -TERM "$pid"
    wait_exit "$pid"
    [ "$code" = 143 ] || fail "SIGTERM: exit code $code, not 143: $(cat "$WORK/part.err")"
    grep -q '"completed":false' "$WORK/part.json" || fail "stopped run not marked incomplete: $(cat "$WORK/part.json")"
    expect_exit 0 "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot --continue
    [ "$(digest_of "$WORK/run/checkpoint.pb")" = "$want" ] || fail "the continued run differs from an uninterrupted one"
    check_metrics "$WORK/run" ;;

  lock)  # a second process on a directory in use is refused, naming the first
    "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot --set 'budget { max_evaluations: 100000000 }' \
      >/dev/null 2>&1 &
    pid=$!
    PIDS+=("$pid")
    wait_rows "$WORK/run/metrics.csv" 10
    expect_exit 2 "$QD_RUN" --resume "$WORK/run/checkpoint.pb" --quiet --no-plot
    expect_stderr "in use by another qdfleet process (pid $pid)"
    expect_exit 2 "$QD_RUN" "$cfg" --out "$WORK/run" --overwrite --quiet --no-plot
    expect_stderr "in use by another qdfleet process (pid $pid)"
    kill -TERM "$pid"
    wait_exit "$pid"
    [ "$code" = 143 ] || fail "first run did not stop cleanly (exit $code)"
    ls "$WORK/run" | grep -q "\.tmp" && fail "temporary files left: $(ls "$WORK/run")"
    expect_exit 0 "$QD_RUN" --resume "$WORK/run/checkpoint.pb" --quiet --no-plot --set 'budget { max_evaluations: 2000 }' ;;

  checkpoints)  # damaged, foreign and corrected checkpoints
    expect_exit 0 "$QD_RUN" "$cfg" --out "$WORK/run" --quiet --no-plot
    cp="$WORK/run/checkpoint.pb"
    size=$(stat -c %s "$cp")
    for damage in flip cut append; do
      cp "$cp" "$WORK/bad.pb"
      case $damage in
        flip) printf '\x5a' | dd of="$WORK/bad.pb" bs=1 seek=$((size / 2)) conv=notrunc status=none ;;
        cut) truncate -s $((size - 7)) "$WORK/bad.pb" ;;
        append) printf 'junk' >>"$WORK/bad.pb" ;;
      esac
      cmp -s "$cp" "$WORK/bad.pb" && fail "$damage did not change the file"
      expect_exit 2 "$QD_ARCHIVE" info "$WORK/bad.pb"
      expect_stderr "damaged checkpoint"
      mkdir -p "$WORK/bad-$damage" && cp "$WORK/bad.pb" "$WORK/bad-$damage/checkpoint.pb"
      expect_exit 2 "$QD_RUN" --resume "$WORK/bad-$damage/checkpoint.pb" --quiet --no-plot
      expect_stderr "damaged checkpoint"
    done
    # The digest tells apart archives whose elites are equal but whose cells differ.
    "$QD_RUN" "$cfg" --set 'archive { cvt { cells: 64 samples: 3000 } } budget { max_evaluations: 300 }' \
      --out "$WORK/cvt1" --quiet --no-plot >/dev/null
    "$QD_RUN" "$cfg" --set 'archive { cvt { cells: 64 samples: 3001 } } budget { max_evaluations: 300 }' \
      --out "$WORK/cvt2" --quiet --no-plot >/dev/null
    [ "$(digest_of "$WORK/cvt1/checkpoint.pb")" != "$(digest_of "$WORK/cvt2/checkpoint.pb")" ] || fail "different centroids, same digest"
    # A corrected archive is not resumed unless asked for.
    expect_exit 0 "$QD_RUN" --reevaluate 2 --resume "$cp" --workers 2 --quiet --no-plot
    expect_exit 2 "$QD_RUN" --resume "$WORK/run/corrected/checkpoint.pb" --out "$WORK/from-corrected" --quiet --no-plot
    expect_stderr "is a corrected archive"
    expect_exit 0 "$QD_RUN" --resume "$WORK/run/corrected/checkpoint.pb" --resume-corrected \
      --out "$WORK/from-corrected" --quiet --no-plot --set 'budget { max_evaluations: 31000 }'
    # A config the machine cannot hold is refused before it allocates.
    expect_exit 2 "$QD_RUN" "$cfg" --set 'archive { grid { shape: [46340, 46340] } }' --out "$WORK/huge" --quiet
    expect_stderr "needs about"
    expect_exit 2 "$QD_RUN" "$cfg" --max-memory 100K --out "$WORK/small" --quiet
    expect_stderr "more than --max-memory 100.0 KiB" ;;

  interrupted_master)  # a stopped master keeps its --exit-on-done workers; they finish the run
    want=$(reference_digest)
    start_worker w1
    start_worker w2
    start_master fleet --quiet
    wait_rows "$WORK/fleet/metrics.csv" 40
    kill -TERM "$pid_fleet"
    wait_exit "$pid_fleet"
    [ "$code" = 143 ] || fail "master exit code $code, not 143"
    sleep 2  # the final STATUS (interrupted) is repeated for a second
    kill -0 "$pid_w1" 2>/dev/null && kill -0 "$pid_w2" 2>/dev/null || fail "a worker left with the interrupted master: $(cat "$WORK/w1.err" "$WORK/w2.err")"
    start_master fleet --quiet --continue
    wait_exit "$pid_fleet"
    [ "$code" = 0 ] || fail "continued master failed (exit $code): $(cat "$WORK/fleet.err")"
    [ "$(digest_of "$WORK/fleet/checkpoint.pb")" = "$want" ] || fail "the continued fleet run differs from qd-run's"
    check_metrics "$WORK/fleet"
    wait_pids 10 "$pid_w1" "$pid_w2"
    kill -0 "$pid_w1" 2>/dev/null && fail "worker w1 did not leave after the completed run"
    kill -0 "$pid_w2" 2>/dev/null && fail "worker w2 did not leave after the completed run"
    true ;;

  fleet_wrong_key)  # keys that differ: both sides say so
    head -c 32 /dev/urandom >"$WORK/a.key"
    head -c 32 /dev/urandom >"$WORK/b.key"
    start_master fleet --key-file "$WORK/a.key"
    start_worker w1 --key-file "$WORK/b.key"
    wait_text "$WORK/w1.err" "without a valid HMAC tag (the last on QD/STATUS)" 15
    wait_text "$WORK/fleet.err" "without a valid HMAC tag (the last on QD/" 15
    wait_text "$WORK/fleet.err" "no worker heard on prefix QD" 20 ;;

  fleet_keyless_master)  # a keyed worker, a master without the key
    head -c 32 /dev/urandom >"$WORK/a.key"
    start_master fleet
    start_worker w1 --key-file "$WORK/a.key"
    wait_text "$WORK/fleet.err" "workers sign their messages (--key-file) but this master has no key" 15
    wait_text "$WORK/w1.err" "without a valid HMAC tag" 15 ;;

  fleet_other_prefix)  # a worker on another prefix hears the master there, and says so
    start_master fleet
    start_worker w1 --prefix elsewhere
    wait_text "$WORK/w1.err" "no master heard on prefix elsewhere" 20
    wait_text "$WORK/w1.err" "masters heard on prefix QD" 20
    wait_text "$WORK/fleet.err" "no worker heard on prefix QD" 20 ;;

  fleet_duplicate_id)  # two workers with one --id
    start_master fleet --set 'budget { max_evaluations: 100000000 }'
    start_worker w1
    "$QD_WORKER" --lcm-url "$url" --id w1 --exit-on-done 2>"$WORK/w1b.err" &
    PIDS+=("$!")
    wait_text "$WORK/fleet.err" "worker id 'w1' is used by two processes" 15 ;;

  fleet_two_masters)  # two runs on one prefix: each master and the worker say so
    start_master m1 --set 'budget { max_evaluations: 100000000 }'
    start_master m2 --set 'seed: 12 budget { max_evaluations: 100000000 }'
    start_worker w1
    wait_text "$WORK/m1.err" "another master" 15
    wait_text "$WORK/m2.err" "another master" 15
    wait_text "$WORK/w1.err" "two masters" 15 ;;

  *) fail "unknown case $case_name" ;;
esac
echo "operator/$case_name: ok"
