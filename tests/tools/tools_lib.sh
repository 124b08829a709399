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

# stop_pid PID: SIGINT, then wait up to 5 s (scaled), then SIGKILL (lcm-logger flushes on SIGINT).
stop_pid() {
  kill -INT "$1" 2>/dev/null || return 0
  wait_pids 5 "$1"
  kill -9 "$1" 2>/dev/null || true
}

# wait_gone PID [SECONDS]: waits for a process to exit on its own (default 5 s, scaled).
wait_gone() {
  wait_pids "${2:-5}" "$1"
  ! kill -0 "$1" 2>/dev/null
}

# channel_count QDLOG_OUTPUT CHANNEL: the MESSAGES column of qd-log's row for CHANNEL.
channel_count() {
  awk -v c="$2" '$1 == c { print $3 }' "$1"
}

# group_members GROUP: memberships of multicast GROUP (dotted quad) in this network
# namespace, from /proc/net/igmp. An LCM udpm process holds two (Debian's LCM joins the group
# with its receive and its send socket).
group_members() {
  local hex
  hex=$(echo "$1" | awk -F. '{ printf "%02X%02X%02X%02X", $4, $3, $2, $1 }')
  awk -v g="$hex" '$1 == g { n += $2 } END { print n + 0 }' /proc/net/igmp
}

# wait_subscribed GROUP N: until N LCM processes listen on GROUP (bounded, 10 s), so no
# message sent afterwards can be missed for want of a subscriber.
wait_subscribed() {
  local deadline
  deadline=$(deadline_after 10)
  phase "waiting for $2 LCM process(es) to join $1"
  while before "$deadline"; do
    [ "$(group_members "$1")" -ge $((2 * $2)) ] && return 0
    sleep 0.1
  done
  fail "$2 LCM process(es) did not join $1 in $(scaled 10) s (members: $(group_members "$1"))"
}

# log_events LOG: the number of events qd-log reads in an lcm-logger file.
log_events() {
  "$QD_LOG" "$1" 2>/dev/null | sed -n 's/^events: \([0-9]*\).*/\1/p'
}

# wait_settled LOG: until LOG stops growing (the same event count over 0.3 s, bounded 10 s),
# once everything that published to the logger has exited.
wait_settled() {
  local last=-1 same=0 n deadline
  deadline=$(deadline_after 10)
  phase "waiting for $1 to stop growing"
  while before "$deadline"; do
    n=$(log_events "$1")
    if [ -n "$n" ] && [ "$n" = "$last" ]; then
      same=$((same + 1))
      [ "$same" -ge 3 ] && return 0
    else
      same=0
    fi
    last=${n:--1}
    sleep 0.1
  done
  fail "$1 kept growing for $(scaled 10) s"
}
