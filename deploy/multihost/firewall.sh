#!/usr/bin/env bash
# Prints (or, with --apply, loads) the nftables rules a fleet host needs: LCM's UDP port
# for the multicast group, the workers' own addresses (239.255.128.0/17, the 1,024 ports
# above it), and IGMP so that switches with IGMP snooping keep forwarding the groups. A table of its own ("qdfleet"), so removing it is one command:
#   nft delete table inet qdfleet
#
#   deploy/multihost/firewall.sh [--apply]
set -euo pipefail
source "$(dirname "$0")/common.sh"
apply=0
case "${1:-}" in
  -h|--help)
    cat <<USAGE
usage: deploy/multihost/firewall.sh [--apply]

Prints the nftables ruleset that accepts UDP port $QD_PORT to group $QD_GROUP, the workers'
own addresses (UDP ports $((QD_PORT + 1))-$((QD_PORT + 1024)) to 239.255.128.0/17) and IGMP (set
QD_GROUP / QD_PORT to change them); --apply loads it (root). The rules only accept:
they matter where an input chain with policy drop exists (firewalld, ufw, a hardened host).
USAGE
    exit 0 ;;
  --apply) apply=1 ;;
  "") ;;
  *) echo "$0: unknown option $1 (see --help)" >&2; exit 2 ;;
esac
rules=$(cat <<NFT
table inet qdfleet {
  chain input {
    type filter hook input priority -10; policy accept;
    ip daddr $QD_GROUP udp dport $QD_PORT accept comment "qdfleet LCM udpm"
    ip daddr 239.255.128.0/17 udp dport $((QD_PORT + 1))-$((QD_PORT + 1024)) accept comment "qdfleet workers' own addresses"
    ip protocol igmp accept comment "IGMP membership reports and queries"
  }
}
NFT
)
if [ "$apply" = 1 ]; then
  nft delete table inet qdfleet 2>/dev/null || true
  nft -f - <<<"$rules"
  echo "$0: loaded table inet qdfleet" >&2
else
  echo "$rules"
fi
