# Shared helpers for the integration tests (sourced). Each test is bounded in time and
# cleans up the processes it started, by PID.
set -euo pipefail

: "${QD_MASTER:?}" "${QD_WORKER:?}" "${QD_RUN:?}" "${QD_ARCHIVE:?}" "${QD_SOURCE_DIR:?}"

WORK=$(mktemp -d /tmp/qdfleet-it-XXXXXX)
PIDS=()

# Every wait below is for an event (a process ending, a row written, a line printed); its
# time limit is a safety net, never the verdict. QD_TIME_SCALE (set by CMake: 1 for Release,
# more for the sanitized builds, which run several times slower) stretches every limit.
: "${QD_TIME_SCALE:=1}"
# scaled SECONDS: SECONDS (a Release build's limit) for this build.
scaled() { echo $(($1 * QD_TIME_SCALE)); }
# phase TEXT: what the test does now; the last one printed says where a test that ran out of
# time (its ctest TIMEOUT) was.
phase() { echo "phase: $*"; }
# deadline_after SECONDS: the epoch second at which a wait of SECONDS (scaled) gives up.
deadline_after() { echo $(($(date +%s) + $(scaled "$1"))); }
# before DEADLINE: true while DEADLINE has not passed.
before() { [ "$(date +%s)" -lt "$1" ]; }

# wait_pids SECONDS PID...: waits, at most SECONDS (scaled) in all, for the processes to exit.
wait_pids() {
  local deadline p
  deadline=$(deadline_after "$1")
  shift
  for p in "$@"; do
    [ -n "$p" ] || continue
    while before "$deadline" && kill -0 "$p" 2>/dev/null; do sleep 0.1; done
  done
}

# stop_pids PID...: SIGTERM (`timeout` passes it on to the program it runs), up to 2 s of
# grace, then SIGKILL to what is left and to its children, by PID: a program left behind by
# a killed `timeout` would keep ctest waiting for its output.
stop_pids() {
  local p c
  for p in "$@"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done
  wait_pids 2 "$@"
  for p in "$@"; do
    [ -n "$p" ] || continue
    for c in $(cat "/proc/$p/task/$p/children" 2>/dev/null); do kill -9 "$c" 2>/dev/null || true; done
    kill -9 "$p" 2>/dev/null || true
  done
}

# Exit codes of a background process that mean it ended as a test ends it: 0, a signal the
# test sent (INT, KILL, TERM), or not a child (127). Anything else (an abort, a sanitizer's
# exit code, a crash) fails the test even when the run survived it. A process the test
# waited for and judged itself is left out with forget_pids.
collect_pids() {
  local p code bad=0
  for p in "$@"; do
    [ -n "$p" ] || continue
    set +e
    wait "$p" 2>/dev/null
    code=$?
    set -e
    case $code in
      0 | 127 | 130 | 137 | 143) ;;
      *) echo "FAIL: background process $p exited with code $code" >&2; bad=1 ;;
    esac
  done
  return $bad
}

# forget_pids PID...: the test collected these itself (and judged their exit codes).
forget_pids() {
  local q p keep=()
  for q in "${PIDS[@]:-}"; do
    for p in "$@"; do [ "$q" = "$p" ] && continue 2; done
    keep+=("$q")
  done
  PIDS=("${keep[@]:-}")
}

cleanup() {
  local status=$?
  stop_pids "${PIDS[@]:-}"
  collect_pids "${PIDS[@]:-}" || status=1
  local m  # file systems a test mounted under $WORK (in its private mount namespace)
  for m in $(awk -v w="$WORK/" 'index($2, w) == 1 { print $2 }' /proc/mounts); do umount "$m" || true; done
  rm -rf "$WORK"
  exit "$status"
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

# digest_of CHECKPOINT [--plugin LIB]: the state digest (archive, emitter state, counters): two runs that
# compare equal by it will also go on identically.
digest_of() {
  "$QD_ARCHIVE" info "$@" | sed -n 's/^state digest: //p'
}

# rows CSV: data rows of a CSV file with a header.
rows() { echo $(($(wc -l <"$1") - 1)); }

# wait_rows FILE N: until metrics.csv FILE has N rows (at most 30 s, scaled).
wait_rows() {
  local deadline
  deadline=$(deadline_after 30)
  phase "waiting for $2 rows in $1"
  # Checked once more at the deadline: a loaded machine may reach it before a first look.
  while :; do
    [ -f "$1" ] && [ "$(rows "$1")" -ge "$2" ] && return 0
    before "$deadline" || break
    sleep 0.05
  done
  fail "$1 did not reach $2 rows in $(scaled 30) s"
}

# wait_text FILE TEXT SECONDS: until FILE contains TEXT (at most SECONDS, scaled).
wait_text() {
  local deadline
  deadline=$(deadline_after "$3")
  phase "waiting for '$2' in $1"
  # Checked once more at the deadline: a loaded machine may reach it before a first look.
  while :; do
    grep -qF -- "$2" "$1" 2>/dev/null && return 0
    before "$deadline" || break
    sleep 0.1
  done
  fail "$1 lacks '$2' after $(scaled "$3") s: $(cat "$1" 2>/dev/null)"
}

# wait_exit PID: waits (at most 120 s, scaled) for a child of this shell to end; its exit
# code in $code.
wait_exit() {
  phase "waiting for process $1 to end"
  wait_pids 120 "$1"
  kill -0 "$1" 2>/dev/null && fail "process $1 did not end in $(scaled 120) s"
  set +e
  wait "$1"
  code=$?
  forget_pids "$1"
  set -e
}

source "$(dirname "${BASH_SOURCE[0]}")/netns.sh"

# Re-executes the calling script inside a private mount namespace, so the tmpfs it mounts
# (a small disk to fill, a read-only one) is seen by nothing else and vanishes with it.
# Exits 77 (skipped) unless running as root with mount namespaces.
enter_private_mountns() {
  if [ "${QD_IN_MOUNTNS:-}" != 1 ]; then
    export QD_IN_MOUNTNS=1
    if [ "$(id -u)" -ne 0 ] || ! unshare -m true 2>/dev/null; then
      echo "SKIP: cannot create a mount namespace (need root)"
      exit 77
    fi
    rm -rf "$WORK"  # the re-executed script makes its own
    exec unshare -m -- bash "$0" "$@"
  fi
  mount --make-rprivate /
}
