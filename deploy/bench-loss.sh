#!/usr/bin/env bash
# Throughput under datagram loss (not a test): one qd-master and 3 qd-worker processes (one
# thread each) over udpm with the README's URL (no recv_buf_size: the default buffer) and the
# config's own scheduler settings, in a private network namespace whose kernel drops LOSS %
# of the UDP datagrams it receives (nftables, as the fault suite). Per loss: evaluations per
# second of the optimisation loop, its ratio to the loss-free run, backup copies and re-issued
# units, and whether the archive is the loss-free run's (the state digest; the script fails
# otherwise). The README's table comes from this script.
#   bash deploy/bench-loss.sh [CONFIG] [EVALUATIONS] [LOSSES...]
# Default: deploy/configs/arm.pbtxt, 200000 evaluations, losses 0 10 33. For a robot config,
# cut its episodes, e.g. QD_SET='task { robot { episode_length: 100 } }'. Every run is bounded
# by QD_RUN_TIMEOUT seconds (default 300). Needs root (unshare -n, nft).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${QD_BENCH_NETNS:-}" != 1 ]; then
  exec unshare -n env QD_BENCH_NETNS=1 bash "$0" "$@"
fi
config=${1:-deploy/configs/arm.pbtxt}
evaluations=${2:-200000}
shift $(( $# > 2 ? 2 : $# ))
losses=("$@")
[ ${#losses[@]} -gt 0 ] || losses=(0 10 33)
bin=${QD_BUILD_DIR:-build}
limit=${QD_RUN_TIMEOUT:-300}
out=$(mktemp -d /tmp/qdfleet-bench-loss-XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$out"
}
trap cleanup EXIT
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
url="udpm://239.255.76.67:7667?ttl=0"
field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p" "$2"; }
digest() { "$bin/qd-archive" info "$1/checkpoint.pb" | sed -n 's/^state digest: //p'; }

echo "config $config, $evaluations evaluations, master + 3 workers, URL $url"
printf '%-6s %12s %8s %10s %10s %8s %s\n' loss eval/s ratio backed_up reissued wall_s archive
base_rate="" base_digest=""
for loss in "${losses[@]}"; do
  nft delete table inet qdbench 2>/dev/null || true
  if [ "$loss" -gt 0 ]; then
    nft add table inet qdbench
    nft add chain inet qdbench in '{ type filter hook input priority 0; }'
    nft add rule inet qdbench in meta l4proto udp numgen random mod 100 lt "$loss" drop
  fi
  pids=()
  for i in 1 2 3; do
    timeout "$limit" "$bin/qd-worker" --lcm-url "$url" --threads 1 --id "bench-w$i" --exit-on-done --quiet &
    pids+=($!)
  done
  run="$out/loss$loss"
  set +e
  timeout "$limit" "$bin/qd-master" "$config" --lcm-url "$url" --out "$run" --overwrite --quiet --no-plot \
    --set "budget { max_evaluations: $evaluations max_generations: 0 } output { checkpoint_every: 0 }" \
    ${QD_SET:+--set "$QD_SET"} >"$run.json" 2>"$run.err"
  status=$?
  set -e
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
  if [ "$status" -ne 0 ]; then
    echo "loss $loss%: qd-master exit $status (limit ${limit}s): $(tail -c 300 "$run.err")" >&2
    exit 1
  fi
  rate=$(field eval_per_s "$run.json")
  d=$(digest "$run")
  if [ -z "$base_rate" ]; then base_rate=$rate; base_digest=$d; fi
  same="same"
  [ "$d" = "$base_digest" ] || same="DIFFERENT"
  printf '%-6s %12.0f %8.3f %10s %10s %8.1f %s\n' "$loss%" "$rate" \
    "$(awk -v a="$rate" -v b="$base_rate" 'BEGIN { print a / b }')" \
    "$(field units_backed_up "$run.json")" "$(field units_reissued "$run.json")" \
    "$(field wall_s "$run.json")" "$same"
  [ "$same" = same ] || { echo "the archive at $loss% loss differs from the first run's" >&2; exit 1; }
done
nft delete table inet qdbench 2>/dev/null || true
