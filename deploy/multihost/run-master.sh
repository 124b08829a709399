#!/usr/bin/env bash
# Runs qd-master on this host for a fleet whose workers run on other hosts of the same LAN
# segment (LCM udpm, multicast TTL 1).
#
#   deploy/multihost/run-master.sh CONFIG [qd-master options...]
#   deploy/multihost/run-master.sh deploy/configs/arm_cvt.pbtxt --out out/lan --key-file fleet.key
set -euo pipefail
source "$(dirname "$0")/common.sh"
case "${1:-}" in
  ""|-h|--help)
    cat <<USAGE
usage: deploy/multihost/run-master.sh CONFIG [qd-master options...]

Starts qd-master on $QD_LCM_URL (set QD_GROUP, QD_PORT, QD_TTL or QD_LCM_URL to change it).
Start workers on the other hosts with deploy/multihost/run-worker.sh and the same settings;
they may start before or after the master. See deploy/multihost/README.md.
USAGE
    [ -n "${1:-}" ] && exit 0 || exit 2 ;;
esac
master=$(qd_binary qd-master "${QD_MASTER:-}")
qd_check_route
exec "$master" "$@" --lcm-url "$QD_LCM_URL"
