#!/usr/bin/env bash
# Installs dependencies, builds, and runs the test suite in three passes, each for what it can
# find (the labels are set in tests/CMakeLists.txt and its subfolders):
#   Release           every test (unit, integration, faults, tools, python)
#   ASan + UBSan      label unit|asan: the unit tests, and the integration tests that exercise
#                     the wire, parsing, resume and the processes' threads
#   ThreadSanitizer   label unit_threads|tsan: the unit tests that start threads (a race needs
#                     two; the others start none), and the fleets whose processes run thread
#                     pools (the master's io thread, worker pools, agents trained on workers)
# Each sanitizer build compiles only the targets its pass runs (the test-pass-<label> targets).
#
#   bash deploy/test.sh                        # every pass (what CI runs)
#   bash deploy/test.sh --quick                # Release build of the unit tests, label unit only
#   QDFLEET_SANITIZE=0 bash deploy/test.sh     # the Release pass alone
#   QDFLEET_ALLOW_SKIPS=1 bash deploy/test.sh  # accept skipped tests (they are listed)
#   QDFLEET_TEST_JOBS=N bash deploy/test.sh    # ctest -j N (default: 3 per core)
#
# At the end of each pass it prints the wall time of each phase and the 15 slowest tests; the
# record of every phase and test of the command is build/test-times.csv
# (pass,phase,name,seconds,result). A test that cannot run here (no network namespaces, no
# JDK, no numpy) reports itself as skipped; a skipped test proves nothing, so the run fails
# unless QDFLEET_ALLOW_SKIPS=1.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() { echo "usage: bash deploy/test.sh [--quick]   (QDFLEET_SANITIZE=0, QDFLEET_ALLOW_SKIPS=1, QDFLEET_TEST_JOBS=N)"; }
quick=0
for a in "$@"; do
  case $a in
    --quick) quick=1 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "deploy/test.sh: unknown option '$a'" >&2; usage >&2; exit 2 ;;
  esac
done

start_all=$(date +%s.%N)
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

bash deploy/install-deps.sh
cores=$(nproc)
# Most integration tests wait on processes and timers rather than compute: ctest runs more
# of them at once than there are cores; a test that computes on several threads declares
# PROCESSORS (it takes as many slots).
jobs=${QDFLEET_TEST_JOBS:-$((3 * cores))}
build_jobs=$cores

mkdir -p build
times=build/test-times.csv
echo "pass,phase,name,seconds,result" >"$times"
pass=""             # the pass in progress, for the record and the summary
failed_passes=()

# record PHASE NAME SECONDS RESULT
record() { echo "$pass,$1,$2,$3,$4" >>"$times"; }

# timed PHASE COMMAND...: runs COMMAND, records its wall time under PHASE; its status is kept.
timed() {
  local phase=$1 t0 rc=0
  shift
  t0=$(now)
  echo "== $pass: $phase"
  "$@" || rc=$?
  record "$phase" "" "$(since "$t0")" "$([ "$rc" = 0 ] && echo ok || echo "failed ($rc)")"
  return "$rc"
}

# summary [PASS]: each phase's wall time and the 15 slowest tests of PASS (every pass when
# empty), and the tests that failed or timed out.
summary() {
  local p=${1:-} rows tests
  rows=$(awk -F, -v p="$p" 'NR > 1 && (p == "" || $1 == p)' "$times")
  tests=$(awk -F, '$2 == "test"' <<<"$rows")
  echo "== time of ${p:-every pass} (from $times)"
  awk -F, '$2 != "test" { printf "  %-8s %-6s %8.1f s  %s\n", $1, $2, $4, $5 }' <<<"$rows"
  awk -F, 'NF { n++; if ($5 != "passed") bad++ } END { printf "  %d tests, %d not passed\n", n, bad }' <<<"$tests"
  echo "  slowest tests:"
  # (awk reads all of sort's output: a `head` closing the pipe early would kill sort with
  # SIGPIPE, and pipefail the script.)
  sort -t, -k4 -rn <<<"$tests" \
    | awk -F, 'NF && ++n <= 15 { printf "  %8.1f s  %-7s %s%s\n", $4, $1, $3, ($5 == "passed" ? "" : "  (" $5 ")") }'
  awk -F, 'NF && $5 != "passed" && $5 != "notrun" { print "  NOT PASSED: " $1 " " $3 " (" $5 ")" }' <<<"$tests"
}

on_exit() {
  local rc=$?
  echo
  summary
  echo "== total $(since "$start_all") s; record in $times"
  awk -F, 'NR > 1 && $2 == "test" { if ($5 == "passed") p++; else if ($5 != "notrun") f++ }
           END { printf "tests: %d passed, %d failed\n", p, f }' "$times"
  [ ${#failed_passes[@]} = 0 ] || echo "== failed: ${failed_passes[*]}" >&2
  exit "$rc"
}
trap on_exit EXIT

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

# record_tests JUNIT: one row per test of the junit file ctest wrote.
record_tests() {
  [ -f "$1" ] || return 0
  awk -v p="$pass" '/<testcase / {
      name = $0; sub(/.*<testcase name="/, "", name); sub(/".*/, "", name)
      sub(/ +# GetParam\(\).*/, "", name); gsub(/,/, ";", name)  # a parameter is not a name; no commas in a CSV field
      t = $0; sub(/.* time="/, "", t); sub(/".*/, "", t)
      s = $0; sub(/.* status="/, "", s); sub(/".*/, "", s)
      if (s == "run") s = "passed"
      printf "%s,test,%s,%.2f,%s\n", p, name, t, s }' "$1" >>"$times"
}

# run_ctest BUILD_DIR [CTEST ARGS]: the suite (or a part); fails on a failed test, on a
# skipped one, and on any report in BUILD_DIR/sanitizer-logs (sanitized builds).
run_ctest() {
  local dir=$1 junit=$1/Testing/results.xml skipped rc=0
  shift
  rm -f "$junit"
  ctest --test-dir "$dir" --output-on-failure -j "$jobs" --output-junit "$PWD/$junit" "$@" || rc=$?
  record_tests "$junit"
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

# run_pass NAME BUILD_DIR "CMAKE OPTIONS" "BUILD TARGETS" CTEST ARGS...: configure, build
# (the targets, or everything when empty), test; the phases timed and recorded.
run_pass() {
  local dir=$2 options=$3 targets=$4 target_args=()
  pass=$1
  shift 4
  [ -z "$targets" ] || target_args=(--target $targets)
  # A build directory made with another compiler is made anew (CMake cannot switch).
  if [ -f "$dir/CMakeCache.txt" ] && [[ $options == *CMAKE_CXX_COMPILER=* ]]; then
    local want=${options#*CMAKE_CXX_COMPILER=}
    grep -q "^CMAKE_CXX_COMPILER:[A-Z]*=.*${want%% *}\$" "$dir/CMakeCache.txt" || rm -rf "$dir"
  fi
  # Ninja for a new build directory (an existing one keeps the generator it was made with).
  local generator=()
  [ -f "$dir/CMakeCache.txt" ] || ! command -v ninja >/dev/null || generator=(-G Ninja)
  # shellcheck disable=SC2086
  timed configure cmake "${generator[@]}" -S . -B "$dir" $options >/dev/null &&
    timed build cmake --build "$dir" -j "$build_jobs" "${target_args[@]}" &&
    rm -rf "$dir/sanitizer-logs" && mkdir -p "$dir/sanitizer-logs" &&
    timed tests run_ctest "$dir" "$@" || { failed_passes+=("$pass"); return 1; }
  summary "$pass"
}

if [ "$quick" = 1 ]; then
  run_pass quick build "-DCMAKE_BUILD_TYPE=Release" "test-pass-unit" -L unit
  exit 0
fi

# The tests that need a CUDA device are deploy/gpu-check.sh's (label gpu).
run_pass release build "-DCMAKE_BUILD_TYPE=Release" "" -LE gpu

if [ "${QDFLEET_SANITIZE:-1}" != 0 ]; then
  # Sanitized builds: clang, -O2 with line tables (-g1, enough for every report's file:line
  # stack). Clang compiles this code about twice as fast as GCC with its sanitizers (and its
  # sanitizers are the reference ones); the Release pass is GCC's, so both compilers build
  # and pass the suite.
  sanitized="-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQDFLEET_BUILD_BENCHMARKS=OFF"
  # Two learning-quality tests (a learner trained for thousands of updates on a regulator)
  # take minutes under ASan and add nothing to what it sees: the other Td3.* and Sac.* tests
  # run the same learners' code. The Release pass runs them.
  asan_skip='^(Td3\.SolvesADiscountedLinearQuadraticRegulator|Sac\.LearnsTheDiscountedLinearQuadraticRegulatorFromItsOwnExploration)$'
  logs=$PWD/build-asan/sanitizer-logs
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:log_path=$logs/asan \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan \
    LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp:print_suppressions=0 \
    run_pass asan build-asan "$sanitized -DQDFLEET_SANITIZE=ON" "test-pass-asan" -L 'unit|asan' -E "$asan_skip"

  logs=$PWD/build-tsan/sanitizer-logs
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tests/tsan.supp:log_path=$logs/tsan \
    run_pass tsan build-tsan "$sanitized -DQDFLEET_TSAN=ON" "test-pass-tsan" -L 'unit_threads|tsan'
fi
