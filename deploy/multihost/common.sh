# Shared by the multi-host scripts (sourced): the fleet URL and the checks every host needs.
# Settings (environment): QD_GROUP (default 239.255.76.67), QD_PORT (7667), QD_TTL (1: the
# LAN segment; raise it only for multicast routed between subnets), QD_LCM_URL (the whole
# URL, overrides the three), QD_BUILD_DIR (default <repo>/build).

QD_GROUP=${QD_GROUP:-239.255.76.67}
QD_PORT=${QD_PORT:-7667}
QD_TTL=${QD_TTL:-1}
QD_LCM_URL=${QD_LCM_URL:-"udpm://$QD_GROUP:$QD_PORT?ttl=$QD_TTL&recv_buf_size=4194304"}
qd_repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
QD_BUILD_DIR=${QD_BUILD_DIR:-$qd_repo/build}

# qd_binary NAME ENV_OVERRIDE: path of a program, or exit 2 with a hint.
qd_binary() {
  local path=${2:-$QD_BUILD_DIR/$1}
  [ -x "$path" ] || { echo "$0: $path not found; build first (README) or set QD_BUILD_DIR" >&2; exit 2; }
  echo "$path"
}

# The group must route out of an interface that carries multicast; LCM cannot open the
# URL otherwise ("cannot open LCM URL").
qd_check_route() {
  local group=${QD_LCM_URL#udpm://}
  group=${group%%:*}
  local dev
  dev=$(ip route get "$group" 2>/dev/null | sed -n 's/.* dev \([^ ]*\).*/\1/p' | head -1)
  if [ -z "$dev" ]; then
    echo "$0: no route to multicast group $group; add one, e.g. ip route add 224.0.0.0/4 dev eth0" >&2
    exit 2
  fi
  if ! ip link show "$dev" 2>/dev/null | grep -q MULTICAST; then
    echo "$0: interface $dev (route to $group) has multicast off: ip link set $dev multicast on" >&2
    exit 2
  fi
  echo "$0: $QD_LCM_URL via $dev" >&2
}
