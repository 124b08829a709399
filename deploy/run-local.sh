#!/usr/bin/env bash
# Starts one qd-master and N qd-worker processes on this machine, talking LCM udpm inside a
# private network namespace (loopback only, multicast on), so nothing leaves the host and no
# system network setting changes. Needs root, or unprivileged user namespaces.
#
#   deploy/run-local.sh N CONFIG [qd-master options...]
#   deploy/run-local.sh 2 deploy/configs/arm_cvt.pbtxt --out out/arm_cvt_fleet
#
# To run the processes in your normal network namespace instead, give loopback a multicast
# route once (as root):  ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo
# and start qd-master / qd-worker yourself with the same --lcm-url.
set -euo pipefail

usage() { echo "usage: $0 N CONFIG [qd-master options...]" >&2; exit 2; }
[ $# -ge 2 ] || usage
workers=$1
shift
[[ "$workers" =~ ^[0-9]+$ ]] && [ "$workers" -ge 1 ] || usage

here=$(cd "$(dirname "$0")/.." && pwd)
bin=${QD_BUILD_DIR:-$here/build}
for b in qd-master qd-worker; do
  [ -x "$bin/$b" ] || { echo "$0: $bin/$b not found; build first (see README) or set QD_BUILD_DIR" >&2; exit 2; }
done
url=${QD_LCM_URL:-"udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"}
threads=${QD_WORKER_THREADS:-1}

if [ "${QD_IN_NETNS:-}" != 1 ]; then
  export QD_IN_NETNS=1
  flags=-n
  [ "$(id -u)" -eq 0 ] || flags=-rn
  exec unshare $flags -- bash "$0" "$workers" "$@"
fi

ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true

pids=()
cleanup() { for p in "${pids[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
for i in $(seq 1 "$workers"); do
  "$bin/qd-worker" --lcm-url "$url" --threads "$threads" --id "local-$i" --exit-on-done --quiet &
  pids+=("$!")
done
echo "run-local: $workers worker process(es) x $threads thread(s) on $url" >&2
"$bin/qd-master" "$@" --lcm-url "$url"
