#!/usr/bin/env bash
# Physics throughput: eval/s per core for 100-step episodes of every physics task, with one
# thread and two, the bare model stepping (no policy, no messaging) as a ratio, and two
# benchmark processes side by side against one.
#
#   deploy/bench-physics.sh [build-dir] [episodes]
set -euo pipefail
build="${1:-build}"
episodes="${2:-200}"
bench="$build/qd-bench-physics"
[ -x "$bench" ] || { echo "no $bench: build first (cmake --build $build)" >&2; exit 2; }

echo "== one process, 1 and 2 threads; pipeline vs bare stepping (100-step episodes)"
"$bench" --episodes "$episodes" --threads 2 --episode-length 100

echo
echo "== ant_omni: one process vs two processes side by side (1 thread each)"
one=$("$bench" --tasks ant_omni --episodes "$episodes" --threads 1 | awk 'NR==2 {print $2}')
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bench" --tasks ant_omni --episodes "$episodes" --threads 1 >"$tmp/a" &
"$bench" --tasks ant_omni --episodes "$episodes" --threads 1 >"$tmp/b" &
wait
two=$(awk 'NR==2 {s += $2} END {print s}' "$tmp/a" "$tmp/b")
awk -v o="$one" -v t="$two" 'BEGIN { printf "one process %.1f eval/s, two processes %.1f eval/s: %.2fx\n", o, t, t / o }'
