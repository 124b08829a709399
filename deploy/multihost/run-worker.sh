#!/usr/bin/env bash
# Runs qd-worker on this host for a master on another host of the same LAN segment.
#
#   deploy/multihost/run-worker.sh [qd-worker options...]
#   deploy/multihost/run-worker.sh --threads "$(nproc)" --key-file fleet.key
set -euo pipefail
source "$(dirname "$0")/common.sh"
case "${1:-}" in
  -h|--help)
    cat <<USAGE
usage: deploy/multihost/run-worker.sh [qd-worker options...]

Starts qd-worker on $QD_LCM_URL (set QD_GROUP, QD_PORT, QD_TTL or QD_LCM_URL to change it),
with --threads defaulting to the number of CPU cores. The worker id defaults to host-pid.
Workers need no configuration of their own: the task travels with every work unit.
USAGE
    exit 0 ;;
esac
worker=$(qd_binary qd-worker "${QD_WORKER:-}")
qd_check_route
args=("$@")
case " $* " in *" --threads "*|*" --threads="*) ;; *) args+=(--threads "$(nproc)") ;; esac
exec "$worker" "${args[@]}" --lcm-url "$QD_LCM_URL"
