#!/usr/bin/env bash
# Throughput benchmarks (not tests): the numbers in the README come from this script.
#   bash deploy/bench.sh [REPEATS]
# 1. qd-run embedded, arm_cvt.pbtxt, 1 and 2 worker threads
# 2. qd-master + 2 qd-worker processes over udpm, inside a private network namespace
# 3. qd-run embedded, arm.pbtxt (grid 100x100, batch 1,024, 1M evaluations), 2 threads
# 4. the whole qd-run process for arm_cvt.pbtxt, plots and final checkpoint included
# 5. where an embedded run's loop time goes, per evaluation (the summary's time fields)
# 6. the master-side micro-benchmark (insertion + selection + variation)
# Each run prints the summary JSON; the table shows the median eval/s over REPEATS runs.
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-5}
bin=${QD_BUILD_DIR:-build}
config=deploy/configs/arm_cvt.pbtxt
out=$(mktemp -d /tmp/qdfleet-bench-XXXXXX)
trap 'rm -rf "$out"' EXIT

field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p"; }
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

run_embedded() {
  "$bin/qd-run" "${2:-$config}" --workers "$1" --out "$out/e" --overwrite --quiet --no-plot
}

run_fleet() {
  unshare -n bash -c '
    set -e
    ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo
    url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
    pids=()
    for i in $(seq 1 '"$1"'); do
      "'"$bin"'/qd-worker" --lcm-url "$url" --id "b$i" --exit-on-done --quiet & pids+=($!)
    done
    "'"$bin"'/qd-master" "'"$config"'" --lcm-url "$url" --out "'"$out"'/f" --overwrite --quiet --no-plot
    for p in "${pids[@]}"; do wait "$p" || true; done'
}

printf "%-44s %12s %10s %10s\n" "setting (arm n=100, CVT 1024, batch 100, 100k evals)" "eval/s" "coverage" "setup_s"
for mode in "embedded 1" "embedded 2" "fleet 2"; do
  set -- $mode
  rates=() cov="" setup=""
  for _ in $(seq 1 "$repeats"); do
    if [ "$1" = embedded ]; then line=$(run_embedded "$2"); else line=$(run_fleet "$2"); fi
    rates+=("$(echo "$line" | field eval_per_s)")
    cov=$(echo "$line" | field coverage)
    setup=$(echo "$line" | field setup_s)
  done
  med=$(printf "%s\n" "${rates[@]}" | median)
  label="qd-run --workers $2"
  [ "$1" = fleet ] && label="qd-master + $2 qd-worker processes (udpm)"
  printf "%-52s %12.0f %9.1f%% %10.2f\n" "$label" "$med" "$cov" "$setup"
done

# Per evaluation, in microseconds of one thread: the master's share of its loop time and
# the evaluation threads' share of theirs (the loop time times the thread count; for the arm
# the master's thread is one of them and evaluates between its handlers).
breakdown() {
  local line=$1 threads=$2
  echo "$line" | awk -v threads="$threads" '
    function f(key,   m) { return match($0, "\"" key "\":[-0-9.e+]+") ? substr($0, RSTART + length(key) + 3, RLENGTH - length(key) - 3) + 0 : 0 }
    { n = f("evaluations"); loop = n / f("eval_per_s"); busy = f("master_busy_s")
      ask = f("emitter_ask_s"); tell = f("emitter_tell_s"); out = f("master_outputs_s"); disp = f("master_dispatch_s")
      wvar = f("worker_variation_s"); weval = f("worker_evaluation_s"); own = f("master_evaluating_s")
      us = 1e6 / n
      printf "  %-58s %8.2f\n", "evaluation (the task, on the evaluation threads)", weval * us
      printf "  %-58s %8.2f\n", "variation on the evaluation threads (rebuilding children)", wvar * us
      printf "  %-58s %8.2f\n", "  of both, on the master'"'"'s thread (with its hand-offs)", own * us
      printf "  %-58s %8.2f\n", "variation on the master (emitter ask)", ask * us
      printf "  %-58s %8.2f\n", "insertion (emitter tell)", tell * us
      printf "  %-58s %8.2f\n", "transport out (writing and publishing units)", disp * us
      printf "  %-58s %8.2f\n", "metrics rows and checkpoints", out * us
      printf "  %-58s %8.2f\n", "the rest of the master (results in, scheduling)", (busy - ask - tell - disp - out) * us
      printf "  %-58s %8.2f\n", "master waiting (neither handling nor evaluating)", (loop - busy - own) * us
      printf "  %-58s %8.2f\n", "all threads waiting (the master'"'"'s included)", (threads * loop - busy - wvar - weval) * us
      printf "  %-58s %8.2f\n", "loop time per evaluation", loop * us }'
}
rates=()
for _ in $(seq 1 "$repeats"); do rates+=("$(run_embedded 2 deploy/configs/arm.pbtxt | field eval_per_s)"); done
printf "%-52s %12.0f\n" "qd-run --workers 2, arm.pbtxt (grid, batch 1024, 1M)" "$(printf "%s\n" "${rates[@]}" | median)"

# The whole process, set-up (k-means) and the end's plots and checkpoint included.
walls=()
for _ in $(seq 1 "$repeats"); do
  start=$(date +%s.%N)
  "$bin/qd-run" "$config" --workers 2 --out "$out/w" --overwrite --quiet >/dev/null
  walls+=("$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')")
done
printf "%-52s %11.2fs\n" "whole qd-run process, arm_cvt.pbtxt, 2 threads" "$(printf "%s\n" "${walls[@]}" | median)"

echo
echo "Where the loop time goes: qd-run --workers 2, microseconds per evaluation (median run of $repeats)"
lines=()
for _ in $(seq 1 "$repeats"); do lines+=("$(run_embedded 2)"); done
median_line=$(for l in "${lines[@]}"; do echo "$(echo "$l" | field eval_per_s) $l"; done | sort -g | sed -n "$(((repeats + 1) / 2))p" | cut -d' ' -f2-)
breakdown "$median_line" 2

if [ -x "$bin/qd-bench-master" ]; then
  echo
  "$bin/qd-bench-master" --benchmark_min_time=0.5
fi
