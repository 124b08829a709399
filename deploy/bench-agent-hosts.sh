#!/usr/bin/env bash
# PBT agents trained over the fleet (not a test): the time a PBT-ME training phase takes on
# the master's one thread alone, then with scheduler.agents_on_workers and 1, 2, ...
# qd-worker processes (one thread each) hosting agents, over udpm in a private network
# namespace. The README's table comes from this script.
#   bash deploy/bench-agent-hosts.sh [CONFIG] [GENERATIONS] [WORKER COUNTS...]
# Default: deploy/configs/pbt_me/reduced/pbt_me_sac_halfcheetah_uni.pbtxt (16 SAC agents,
# 64-64 networks, 500 training steps each a phase), 7 generations (3 training phases), workers
# 1 2 3. Needs root (unshare -n). Every run's archive and agents must be the master-alone
# run's (same state digest), or the script fails.
set -euo pipefail
cd "$(dirname "$0")/.."
config=${1:-deploy/configs/pbt_me/reduced/pbt_me_sac_halfcheetah_uni.pbtxt}
generations=${2:-7}
shift $(( $# > 2 ? 2 : $# ))
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(1 2 3)
bin=${QD_BUILD_DIR:-build}
out=$(mktemp -d /tmp/qdfleet-bench-agents-XXXXXX)
trap 'rm -rf "$out"' EXIT
field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p"; }
emitter=$(sed -n 's/^ *\(pbt_me\|pbt\) *{.*/\1/p' "$config" | head -1)
[ -n "$emitter" ] || { echo "$config: not a pbt_me or pbt config" >&2; exit 2; }

# run_fleet WORKERS ON_WORKERS: qd-master (one training thread) and WORKERS qd-worker processes.
run_fleet() {
  unshare -n bash -c '
    set -e
    ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo
    url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
    pids=()
    for i in $(seq 1 '"$1"'); do
      "'"$bin"'/qd-worker" --lcm-url "$url" --id "b$i" --exit-on-done --quiet & pids+=($!)
    done
    "'"$bin"'/qd-master" "'"$config"'" --lcm-url "$url" --out "'"$out"'/f'"$1$2"'" --overwrite --quiet --no-plot \
      --set "budget { max_evaluations: 0 max_generations: '"$generations"' }" \
      --set "emitter { '"$emitter"' { agents { threads: 1 } } }" \
      --set "scheduler { agents_on_workers: '"$2"' }"
    for p in "${pids[@]}"; do wait "$p" || true; done'
}
digest() { "$bin/qd-archive" info "$1/checkpoint.pb" | sed -n 's/^state digest: //p'; }

phases=$(( (generations - 1) / 2 ))
printf "%-52s %12s %10s %16s\n" "$(basename "$config" .pbtxt), $phases training phases" "s/phase" "speed-up" "sent B/agent"
line=$(run_fleet 1 false)
base=$(echo "$line" | field emitter_training_s)
want=$(digest "$out/f1false")
printf "%-52s %12.2f %9.2fx %16s\n" "master's thread alone (1 worker evaluates)" "$(awk -v t="$base" -v p="$phases" 'BEGIN { print t / p }')" 1 "-"
for w in "${counts[@]}"; do
  line=$(run_fleet "$w" true)
  t=$(echo "$line" | field training_s)
  [ "$(digest "$out/f${w}true")" = "$want" ] || { echo "archive or agents differ with $w workers" >&2; exit 1; }
  by_workers=$(echo "$line" | field agents_trained_by_workers)
  by_master=$(echo "$line" | field agents_trained_by_master)
  units=$(echo "$line" | field train_units)
  printf "%-52s %12.2f %9.2fx %16.0f   (%s of %s agents from workers; buffers %s whole, %s updated)\n" \
    "master's thread + $w qd-worker process(es)" "$(awk -v t="$t" -v p="$phases" 'BEGIN { print t / p }')" \
    "$(awk -v a="$base" -v b="$t" 'BEGIN { print a / b }')" \
    "$(awk -v b="$(echo "$line" | field train_bytes_sent)" -v u="$units" 'BEGIN { print (u > 0 ? b / u : 0) }')" \
    "$by_workers" "$((by_workers + by_master))" "$(echo "$line" | field train_buffers_whole)" \
    "$(echo "$line" | field train_buffers_updated)"
done
echo "cores on this machine: $(nproc) (processes beyond them share cores)"
