#!/usr/bin/env bash
# Policy-gradient variation over the fleet (not a test): PGA-ME's time a generation spends on
# its policy-gradient children, computed on the master's one thread alone, then with
# scheduler.policy_gradients_on_workers and 1, 2, ... qd-worker processes (one thread each)
# over udpm in a private network namespace. The README's table comes from this script.
#   bash deploy/bench-pg-fleet.sh [CONFIG] [GENERATIONS] [WORKER COUNTS...]
# Default: deploy/configs/pga_me/pga_me_walker2d_uni.pbtxt (the paper's settings: 49
# children a generation, 100 Adam steps each, 256-256 critic), 6 generations (the first has
# no children), workers 1 2 3. Needs root (unshare -n). Every run's archive must be the
# master-alone run's (same state digest), or the script fails.
set -euo pipefail
cd "$(dirname "$0")/.."
config=${1:-deploy/configs/pga_me/pga_me_walker2d_uni.pbtxt}
generations=${2:-6}
shift $(( $# > 2 ? 2 : $# ))
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(1 2 3)
bin=${QD_BUILD_DIR:-build}
out=$(mktemp -d /tmp/qdfleet-bench-pg-XXXXXX)
trap 'rm -rf "$out"' EXIT
field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p"; }

# run_fleet WORKERS ON_WORKERS: qd-master (one learner thread) and WORKERS qd-worker processes.
run_fleet() {
  unshare -n bash -c '
    set -e
    ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo
    url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
    pids=()
    for i in $(seq 1 '"$1"'); do
      "'"$bin"'/qd-worker" --lcm-url "$url" --id "b$i" --exit-on-done --quiet & pids+=($!)
    done
    "'"$bin"'/qd-master" "'"$config"'" --lcm-url "$url" --out "'"$out"'/f'"$1$2"'" --overwrite --quiet --no-plot \
      --set "budget { max_evaluations: 0 max_generations: '"$generations"' }" \
      --set "emitter { pga_me { threads: 1 } }" \
      --set "scheduler { policy_gradients_on_workers: '"$2"' }"
    for p in "${pids[@]}"; do wait "$p" || true; done'
}
digest() { "$bin/qd-archive" info "$1/checkpoint.pb" | sed -n 's/^state digest: //p'; }

children_gens=$((generations - 1))
printf "%-58s %12s %10s %14s\n" "$(basename "$config" .pbtxt), $children_gens generations with children" "s/generation" "speed-up" "work B/eval"
line=$(run_fleet 1 false)
base=$(echo "$line" | field emitter_ask_s)
want=$(digest "$out/f1false")
per=$(awk -v t="$base" -v g="$children_gens" 'BEGIN { print t / g }')
printf "%-58s %12.2f %9.2fx %14.0f\n" "master's thread alone (1 worker evaluates)" "$per" 1 "$(echo "$line" | field work_bytes_per_eval)"
for w in "${counts[@]}"; do
  line=$(run_fleet "$w" true)
  t=$(echo "$line" | field pg_variation_s)
  [ "$(digest "$out/f${w}true")" = "$want" ] || { echo "archive differs with $w workers" >&2; exit 1; }
  per=$(awk -v t="$t" -v g="$children_gens" 'BEGIN { print t / g }')
  printf "%-58s %12.2f %9.2fx %14.0f   (%s of %s children from workers)\n" "master's thread + $w qd-worker process(es)" "$per" \
    "$(awk -v a="$base" -v b="$t" 'BEGIN { print a / b }')" "$(echo "$line" | field work_bytes_per_eval)" \
    "$(echo "$line" | field pg_children_by_workers)" \
    "$(( $(echo "$line" | field pg_children_by_workers) + $(echo "$line" | field pg_children_by_master) ))"
done
echo "cores on this machine: $(nproc) (processes beyond them share cores)"
