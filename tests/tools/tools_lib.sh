# Helpers for the operator-tool tests (sourced after ../integration/lib.sh).

: "${QD_TOP:?}" "${QD_LOG:?}" "${QD_PNG_PROBE:?}" "${QD_ARCHIVE_CHECK:?}" "${QD_WIRE_SAMPLE:?}"

skip() {
  echo "SKIP: $*"
  exit 77
}

# expect_png FILE WIDTH HEIGHT [MIN_PERCENT]: a readable PNG of that size with more than 20
# colours and at least MIN_PERCENT (default 20) % of its pixels not white: axes, text and
# data, not a blank canvas.
expect_png() {
  [ -s "$1" ] || fail "$1 missing or empty"
  local probe
  probe=$("$QD_PNG_PROBE" "$1") || fail "$1 is not a readable PNG"
  read -r w h colours nonwhite <<<"$probe"
  [ "$w" = "$2" ] && [ "$h" = "$3" ] || fail "$1 is ${w}x${h}, want $2x$3"
  [ "$colours" -gt 20 ] || fail "$1 has only $colours colours"
  awk -v f="$nonwhite" -v m="${4:-20}" 'BEGIN { exit !(f >= m) }' || fail "$1 is nearly blank ($nonwhite % not white)"
}

# stop_pid PID: SIGINT, then wait up to 5 s, then SIGKILL (lcm-logger flushes on SIGINT).
stop_pid() {
  kill -INT "$1" 2>/dev/null || return 0
  for _ in $(seq 1 50); do kill -0 "$1" 2>/dev/null || return 0; sleep 0.1; done
  kill -9 "$1" 2>/dev/null || true
}

# wait_gone PID [TENTHS]: waits for a process to exit on its own (default 5 s).
wait_gone() {
  for _ in $(seq 1 "${2:-50}"); do kill -0 "$1" 2>/dev/null || return 0; sleep 0.1; done
  return 1
}

# channel_count QDLOG_OUTPUT CHANNEL: the MESSAGES column of qd-log's row for CHANNEL.
channel_count() {
  awk -v c="$2" '$1 == c { print $3 }' "$1"
}
