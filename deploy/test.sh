#!/usr/bin/env bash
# Installs dependencies, builds, and runs the whole test suite (unit + integration + the
# fault-injection suite), then the same suite again under AddressSanitizer and
# UndefinedBehaviorSanitizer, then the unit tests and a fleet under ThreadSanitizer.
#   bash deploy/test.sh                    # everything (what CI runs)
#   QDFLEET_SANITIZE=0 bash deploy/test.sh # skip the sanitizer passes
#   QDFLEET_ALLOW_SKIPS=1 bash deploy/test.sh  # accept skipped tests (they are listed)
# A test that cannot run here (no network namespaces, no JDK, no numpy) reports itself as
# skipped; a skipped test proves nothing, so the run fails unless QDFLEET_ALLOW_SKIPS=1.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
jobs=$(nproc)

# check_sanitizer_logs DIR: fails, printing them, if any process wrote a sanitizer report.
# Every process of the suite (a worker in the background included, whose death the master
# survives by design) writes its report to DIR/<tool>.<pid>, so none is lost.
check_sanitizer_logs() {
  local reports
  reports=$(find "$1" -type f 2>/dev/null | sort)
  [ -n "$reports" ] || return 0
  for f in $reports; do
    echo "== sanitizer report $f"
    head -c 20000 "$f"
  done
  echo "error: $(echo "$reports" | wc -l) sanitizer report(s) in $1" >&2
  return 1
}

# run_ctest BUILD_DIR [CTEST ARGS]: the suite (or a part); fails on a failed test, on a
# skipped one, and on any report in BUILD_DIR/sanitizer-logs (sanitized builds).
run_ctest() {
  local dir=$1 junit=$1/Testing/results.xml skipped rc=0
  shift
  rm -f "$junit"
  ctest --test-dir "$dir" --output-on-failure -j "$jobs" --output-junit "$PWD/$junit" "$@" || rc=$?
  if [ -d "$dir/sanitizer-logs" ]; then check_sanitizer_logs "$dir/sanitizer-logs" || rc=1; fi
  [ "$rc" = 0 ] || return "$rc"
  # Each skipped test with the SKIP: line it printed (its reason).
  skipped=$(awk '/<testcase /{ skip = /status="(notrun|disabled)"/; if (skip) { sub(/.*name="/, ""); sub(/".*/, ""); print "  " $0 } }
                 skip && /SKIP:/ { sub(/.*SKIP:/, "    "); print }' "$junit")
  [ -n "$skipped" ] || return 0
  echo "skipped tests in $dir:"
  echo "$skipped"
  if [ "${QDFLEET_ALLOW_SKIPS:-0}" = 1 ]; then
    echo "accepted: QDFLEET_ALLOW_SKIPS=1"
  else
    echo "error: a skipped test proves nothing; fix what it needs, or accept with QDFLEET_ALLOW_SKIPS=1" >&2
    return 1
  fi
}

# build_sanitized BUILD_DIR CMAKE_OPTION: a sanitized build with an empty log directory.
build_sanitized() {
  cmake -S . -B "$1" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$2" -DQDFLEET_BUILD_BENCHMARKS=OFF
  cmake --build "$1" -j "$jobs"
  rm -rf "$1/sanitizer-logs" && mkdir -p "$1/sanitizer-logs"
}

echo "== Release build and tests"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$jobs"
# The tests that need a CUDA device are deploy/gpu-check.sh's (label gpu).
run_ctest build -LE gpu

if [ "${QDFLEET_SANITIZE:-1}" != 0 ]; then
  echo "== ASan + UBSan build and tests"
  build_sanitized build-asan -DQDFLEET_SANITIZE=ON
  logs=$PWD/build-asan/sanitizer-logs
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:log_path=$logs/asan \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan \
    LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp:print_suppressions=0 \
    run_ctest build-asan -LE gpu

  echo "== ThreadSanitizer build: unit tests and a fleet of worker processes"
  build_sanitized build-tsan -DQDFLEET_TSAN=ON
  logs=$PWD/build-tsan/sanitizer-logs
  # TD3's LQR test is one thread of matrix products (minutes under TSan, nothing for it to
  # see); the Release and ASan passes run it.
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tests/tsan.supp:log_path=$logs/tsan \
    run_ctest build-tsan -L 'unit|tsan' -E '^Td3\.SolvesADiscountedLinearQuadraticRegulator$'
fi
