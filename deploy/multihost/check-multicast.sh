#!/usr/bin/env bash
# Diagnoses the multicast set-up of this host for a multi-host fleet: the route to the
# group, the interface's multicast flag, group memberships, reverse-path filtering, socket
# buffer limits, and the IGMP snooping state of any local Linux bridge.
#
#   deploy/multihost/check-multicast.sh
set -uo pipefail
source "$(dirname "$0")/common.sh"
case "${1:-}" in
  -h|--help)
    echo "usage: deploy/multihost/check-multicast.sh"
    echo
    echo "Prints what this host does with group $QD_GROUP (set QD_GROUP to check another) and hints."
    exit 0 ;;
esac
echo "URL: $QD_LCM_URL"
route=$(ip route get "$QD_GROUP" 2>&1)
echo "route to $QD_GROUP: $route"
dev=$(sed -n 's/.* dev \([^ ]*\).*/\1/p' <<<"$route" | head -1)
if [ -n "$dev" ]; then
  ip link show "$dev" | head -1
  ip link show "$dev" | grep -q MULTICAST || echo "HINT: ip link set $dev multicast on"
  [ "$dev" = lo ] && echo "HINT: the group routes to loopback: workers on other hosts will not hear it (ip route add 224.0.0.0/4 dev eth0)"
  echo "memberships on $dev (a running qd-master or qd-worker joins $QD_GROUP):"
  ip maddr show dev "$dev" | sed -n 's/^ *inet /  /p'
  rp=$(cat "/proc/sys/net/ipv4/conf/$dev/rp_filter" 2>/dev/null || echo "?")
  echo "rp_filter on $dev: $rp (1 = strict: drops multicast from sources not routed back through $dev)"
fi
echo "net.core.rmem_max: $(cat /proc/sys/net/core/rmem_max) (the URL asks for 4194304)"
for br in /sys/class/net/*/bridge; do
  [ -d "$br" ] || continue
  name=$(basename "$(dirname "$br")")
  echo "bridge $name: multicast_snooping=$(cat "$br/multicast_snooping") multicast_querier=$(cat "$br/multicast_querier")"
  [ "$(cat "$br/multicast_snooping")" = 1 ] && [ "$(cat "$br/multicast_querier")" = 0 ] && \
    echo "HINT: snooping without a querier can stop forwarding the group after a few minutes: ip link set $name type bridge mcast_querier 1 (or mcast_snooping 0)"
done
exit 0
