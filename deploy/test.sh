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

# run_ctest BUILD_DIR [CTEST ARGS]: the suite (or a part); fails on a failed test and on a
# skipped one.
run_ctest() {
  local dir=$1 junit=$1/Testing/results.xml skipped rc=0
  shift
  rm -f "$junit"
  ctest --test-dir "$dir" --output-on-failure -j "$jobs" --output-junit "$PWD/$junit" "$@" || rc=$?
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

echo "== Release build and tests"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$jobs"
run_ctest build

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

if [ "${QDFLEET_SANITIZE:-1}" != 0 ]; then
  echo "== ASan + UBSan build and tests"
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQDFLEET_SANITIZE=ON \
    -DQDFLEET_BUILD_BENCHMARKS=OFF
  cmake --build build-asan -j "$jobs"
  logs=$PWD/build-asan/sanitizer-logs
  rm -rf "$logs" && mkdir -p "$logs"
  status=0
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:log_path=$logs/asan \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan \
    LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp:print_suppressions=0 \
    run_ctest build-asan || status=1
  check_sanitizer_logs "$logs" || status=1
  [ "$status" = 0 ]

  echo "== ThreadSanitizer build: unit tests and a fleet of worker processes"
  cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQDFLEET_TSAN=ON \
    -DQDFLEET_BUILD_BENCHMARKS=OFF
  cmake --build build-tsan -j "$jobs"
  logs=$PWD/build-tsan/sanitizer-logs
  rm -rf "$logs" && mkdir -p "$logs"
  status=0
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tests/tsan.supp:log_path=$logs/tsan \
    run_ctest build-tsan -L 'unit|tsan' || status=1
  check_sanitizer_logs "$logs" || status=1
  [ "$status" = 0 ]
fi
