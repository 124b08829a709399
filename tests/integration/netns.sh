# enter_private_netns (sourced by lib.sh and in_netns.sh).
# Re-executes the calling script inside a private network namespace whose loopback carries
# multicast, so LCM udpm traffic never leaves this test. Exits 77 (skipped) when namespaces
# are not available.
enter_private_netns() {
  if [ "${QD_IN_NETNS:-}" != 1 ]; then
    export QD_IN_NETNS=1
    local flags=-n
    [ "$(id -u)" -eq 0 ] || flags=-rn
    if ! unshare $flags true 2>/dev/null; then
      echo "SKIP: cannot create a network namespace (need root or user namespaces)"
      exit 77
    fi
    [ -z "${WORK:-}" ] || rm -rf "$WORK"  # the re-executed script makes its own
    exec unshare $flags -- bash "$0" "$@"
  fi
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
}

