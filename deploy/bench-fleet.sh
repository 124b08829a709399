#!/usr/bin/env bash
# Master capacity and network cost at fleet scale (not a test): one qd-master and WORKERS
# qd-worker processes (one thread each, --null-evaluator: pseudo-results at once, so the
# master and the network are what is measured), each process in a network namespace of its
# own ("hosts"), all on one Linux bridge (IGMP snooping on, with a querier, as a managed
# switch), over udpm with multicast TTL 1. Reports evaluations per second of the loop, the
# master's CPU, bytes and packets per evaluation each way on the master's link, and, per
# worker, the bytes its link received against its own share (the work units addressed to it,
# and the parent announcements, which every worker needs once): 1 would be point-to-point delivery, WORKERS means every worker receives all the work.
# With own addresses the results go to the master's address, so no worker receives another's.
#   bash deploy/bench-fleet.sh [CONFIG] [WORKERS] [EVALUATIONS]
# Default: deploy/configs/arm.pbtxt, 32 workers, 1000000 evaluations. QD_SHARED_GROUP=1 runs
# master and workers with --shared-group-only (every unit on the shared group, as lcm-logger
# needs), for the comparison. QD_NULL_RECIPES=1 runs the workers with --null-recipes: they
# answer from each candidate's recipe without rebuilding it (no parent held), so that the
# master alone sets the pace. The README's figures come from this script. Every process is
# bounded by QD_RUN_TIMEOUT seconds (default 300). Needs root (unshare -n, ip netns).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${QD_BENCH_NETNS:-}" != 1 ]; then
  exec unshare -n env QD_BENCH_NETNS=1 bash "$0" "$@"
fi
config=${1:-deploy/configs/arm.pbtxt}
workers=${2:-32}
evaluations=${3:-1000000}
bin=${QD_BUILD_DIR:-build}
shared=${QD_SHARED_GROUP:-}  # 1: everything on the shared group (--shared-group-only), as before own addresses
[ "$shared" = 1 ] || shared=""
recipes=${QD_NULL_RECIPES:-}  # 1: workers answer from each candidate's recipe (--null-recipes)
[ "$recipes" = 1 ] || recipes=""
limit=${QD_RUN_TIMEOUT:-300}
for b in qd-master qd-worker; do
  [ -x "$bin/$b" ] || { echo "$0: $bin/$b not found; build first (README) or set QD_BUILD_DIR" >&2; exit 2; }
done
[ "$workers" -ge 1 ] && [ "$workers" -le 200 ] || { echo "$0: WORKERS must be 1..200" >&2; exit 2; }
out=$(mktemp -d /tmp/qdfleet-bench-fleet-XXXXXX)
tag="qdb$$"
hosts=(m)
for ((i = 1; i <= workers; ++i)); do hosts+=("w$i"); done
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  for h in "${hosts[@]}"; do ip netns del "$tag$h" 2>/dev/null || true; done
  if [ "${QD_KEEP:-}" = 1 ]; then echo "kept $out" >&2; else rm -rf "$out"; fi
}
trap cleanup EXIT

# The switch lives in this (private) namespace; every host is a namespace with one veth.
# Until its querier is active (about 10 s after it starts: measured here, whatever
# mcast_query_response_interval says) a snooping bridge floods every group to every port.
ip link add qdbr type bridge mcast_snooping 1 mcast_querier 1
ip link set qdbr up
bridge_up=$SECONDS
n=0
for h in "${hosts[@]}"; do
  ns="$tag$h"
  ip netns add "$ns"
  ip link add "p$h" type veth peer name eth0 netns "$ns"
  ip link set "p$h" master qdbr up
  ip -n "$ns" link set lo up
  ip -n "$ns" addr add "10.77.$((n / 250)).$((n % 250 + 1))/16" dev eth0
  ip -n "$ns" link set eth0 multicast on up
  ip -n "$ns" route add 224.0.0.0/4 dev eth0
  n=$((n + 1))
done
url="udpm://239.255.76.67:7667?ttl=1"
while [ $((SECONDS - bridge_up)) -lt 12 ]; do sleep 0.5; done

# counter PORT FIELD: a stat of the switch port of a host (tx: what the host received).
counter() {
  ip -j -s link show dev "$1" | python3 -c \
    "import json,sys; s=json.load(sys.stdin)[0]['stats64']; print(s['$2']['$3'])"
}
declare -A before
for h in "${hosts[@]}"; do
  for f in "rx bytes" "rx packets" "tx bytes" "tx packets"; do
    before["$h $f"]=$(counter "p$h" $f)
  done
done

for ((i = 1; i <= workers; ++i)); do
  ip netns exec "${tag}w$i" timeout "$limit" "$bin/qd-worker" --lcm-url "$url" --threads 1 \
    --id "bench-w$i" --null-evaluator ${recipes:+--null-recipes} --exit-on-done ${shared:+--shared-group-only} \
    2>"$out/w$i.err" &
  pids+=($!)
done
echo "config $config, $evaluations evaluations, 1 master + $workers null workers${recipes:+ (answering from recipes)} (one namespace each) on a bridge, URL $url${shared:+, shared group only}"
set +e
# The subshell's `times` gives the master's CPU (its only child).
( ip netns exec "${tag}m" timeout "$limit" "$bin/qd-master" "$config" --lcm-url "$url" --out "$out/run" \
    --overwrite --quiet --no-plot ${shared:+--shared-group-only} \
    --set "budget { max_evaluations: $evaluations max_generations: 0 max_environment_steps: 0 } output { checkpoint_every: 0 }" \
    ${QD_SET:+--set "$QD_SET"} >"$out/run.json" 2>"$out/run.err"
  s=$?; times >"$out/times"; exit $s )
status=$?
set -e
for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
pids=()
if [ "$status" -ne 0 ]; then
  echo "qd-master exit $status (limit ${limit}s): $(tail -c 400 "$out/run.err")" >&2
  exit 1
fi
field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p" "$out/run.json"; }
evals=$(field evaluations)
wall=$(field wall_s)
cpu=$(awk 'NR == 2 { for (i = 1; i <= 2; ++i) { split($i, t, "m"); sub("s", "", t[2]); s += 60 * t[1] + t[2] } print s }' "$out/times")
delta() { echo $(( $(counter "p$1" $2 $3) - ${before["$1 $2 $3"]} )); }
# The master's port: rx is what the master sent, tx what it received.
m_sent_b=$(delta m rx bytes) m_sent_p=$(delta m rx packets)
m_recv_b=$(delta m tx bytes) m_recv_p=$(delta m tx packets)
per() { awk -v a="$1" -v b="$evals" 'BEGIN { printf "%.3g", a / b }'; }
printf 'evaluations          %s in %.2f s: %.0f eval/s\n' "$evals" "$wall" "$(field eval_per_s)"
printf 'master CPU           %.2f s (%.0f%% of one core over the run)\n' "$cpu" \
  "$(awk -v c="$cpu" -v w="$wall" 'BEGIN { print 100 * c / w }')"
echo "master -> fleet      $(per "$m_sent_b") bytes, $(per "$m_sent_p") packets per evaluation (link); work payload $(field work_bytes_per_eval) bytes, of which parents $(per "$(field parent_bytes)")"
echo "fleet -> master      $(per "$m_recv_b") bytes, $(per "$m_recv_p") packets per evaluation (link); result payload $(field result_bytes_per_eval) bytes"
echo "results              $(field results_via_reply_address) heard on the master's own address"
[ "$(field parents_announced)" = 0 ] && [ "$(field parents_as_recipes)" = 0 ] ||
  echo "parents              $(field parents_announced) announced whole, $(field parents_as_recipes) as recipes ($(field parents_recipes_repeated) again), $(field parents_repeated) sent again on request, $(field parent_requests_unknown) unknown"
echo "recovery             $(field units_backed_up) backup copies, $(field units_reissued) units re-issued (both follow lost datagrams)"
# Per worker: what its link received against the work addressed to it.
ratios=()
total_recv=0 total_own=0 idle=()
for ((i = 1; i <= workers; ++i)); do
  recv=$(delta "w$i" tx bytes)
  own=$(sed -n 's/.* \([0-9]*\) work bytes received.*/\1/p' "$out/w$i.err" | tail -1)
  [ -n "$own" ] || { echo "worker w$i did not report: $(tail -c 300 "$out/w$i.err")" >&2; exit 1; }
  # The parents units name by reference are multicast once to all: each worker's share too.
  parents=$(sed -n 's/.* \([0-9]*\) parent bytes received.*/\1/p' "$out/w$i.err" | tail -1)
  # A worker the run ended without (it was heard after the last unit went out) has no share.
  [ "$own" -gt 0 ] || { idle+=("w$i"); continue; }
  own=$((own + ${parents:-0}))
  ratios+=("$(awk -v a="$recv" -v b="$own" 'BEGIN { print a / b }')")
  total_recv=$((total_recv + recv)) total_own=$((total_own + own))
done
[ "${#ratios[@]}" -gt 0 ] || { echo "no worker received work" >&2; exit 1; }
printf '%s\n' "${ratios[@]}" | sort -g | awk -v r="$total_recv" -v o="$total_own" '
  { v[NR] = $1 }
  END { printf "per worker received  %.0f bytes, %.2fx its own share (median %.2fx, max %.2fx over %d workers)\n",
               r / NR, r / o, v[int((NR + 1) / 2)], v[NR], NR }'
[ "${#idle[@]}" -eq 0 ] || echo "no work for          ${idle[*]} (the run ended first)"
