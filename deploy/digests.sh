#!/usr/bin/env bash
# The state digest of every shipped config after its first generations: a restructuring that
# changes no behaviour leaves every line the same.
#   bash deploy/digests.sh [--generations N] [--evaluations M] [BUILD_DIR] > digests.txt
# (defaults: 2 generations, at most 256 evaluations, build/). Compare two trees' outputs
# with diff. Each run is qd-run with 2 worker threads and the config's own seed, its budget
# cut to N generations or M evaluations (a generation cut short by the budget included); a
# config that cannot run here (a plugin it names, a missing device) is listed with its exit
# code instead of a digest.
set -uo pipefail
generations=2 evaluations=256
while [ $# -gt 0 ]; do
  case $1 in
    --generations) generations=$2; shift 2 ;;
    --evaluations) evaluations=$2; shift 2 ;;
    *) break ;;
  esac
done
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
run="$build/qd-run" archive="$build/qd-archive"
for tool in "$run" "$archive"; do
  [ -x "$tool" ] || { echo "digests.sh: $tool not built (cmake --build $build)" >&2; exit 2; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
n=0
while IFS= read -r cfg; do
  n=$((n + 1))
  name=${cfg#"$root"/deploy/configs/}
  echo "[$n] $name" >&2
  rm -rf "$work/out"
  mkdir "$work/out"
  if "$run" "$cfg" --workers 2 --quiet --no-plot --out "$work/out" \
      --set "budget { max_generations: $generations max_evaluations: $evaluations }" >"$work/stdout" 2>"$work/stderr"; then
    echo "$name $("$archive" info "$work/out/checkpoint.pb" | sed -n 's/^state digest: //p')"
  else
    echo "$name exit $? $(tail -1 "$work/stderr")"
  fi
done < <(find "$root/deploy/configs" -name '*.pbtxt' | sort)
