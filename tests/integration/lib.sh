# Shared helpers for the integration tests (sourced). Each test is bounded in time and
# cleans up the processes it started, by PID.
set -euo pipefail

: "${QD_MASTER:?}" "${QD_WORKER:?}" "${QD_RUN:?}" "${QD_ARCHIVE:?}" "${QD_SOURCE_DIR:?}"

WORK=$(mktemp -d /tmp/qdfleet-it-XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]:-}"; do
    [ -n "$p" ] && kill -9 "$p" 2>/dev/null || true
  done
  rm -rf "$WORK"
}
trap cleanup EXIT

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# expect_exit CODE CMD...: runs CMD, checks its exit code, keeps stderr in $WORK/stderr.
expect_exit() {
  local want=$1
  shift
  set +e
  "$@" >"$WORK/stdout" 2>"$WORK/stderr"
  local got=$?
  set -e
  [ "$got" -eq "$want" ] || fail "exit $got (want $want): $* -- stderr: $(cat "$WORK/stderr")"
}

# expect_stderr TEXT: the last expect_exit's stderr contains TEXT.
expect_stderr() {
  grep -qF -- "$1" "$WORK/stderr" || fail "stderr lacks '$1': $(cat "$WORK/stderr")"
}

# json_field FILE KEY: a numeric field of the one-line summary JSON.
json_field() {
  sed -n "s/.*\"$2\":\([^,}]*\).*/\1/p" "$1"
}

digest_of() {
  "$QD_ARCHIVE" info "$1" | sed -n 's/^digest: //p'
}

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
    exec unshare $flags -- bash "$0" "$@"
  fi
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
}
