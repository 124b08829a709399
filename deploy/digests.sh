#!/usr/bin/env bash
# The state digest of every shipped config after its first generations: a restructuring that
# changes no behaviour leaves every line the same.
#   bash deploy/digests.sh [--generations N] [--evaluations M] [--timeout S] [BUILD_DIR [CONFIG...]] > digests.txt
# (defaults: 2 generations, at most 256 evaluations, 120 s a config, build/, every config of
# deploy/configs; CONFIG names one relative to it). Compare two builds' outputs with diff.
# Each run is qd-run with 2 worker threads and the config's own seed, its budget cut to N
# generations or M evaluations (a generation cut short by the budget included). A config
# that cannot run here (a plugin it names, a missing device) is listed with its exit code,
# and one that runs longer than S seconds (a PBT generation trains for minutes; killed 5 s
# after its SIGTERM if it has not stopped by then) as
# "timeout", instead of a digest.
set -uo pipefail
generations=2 evaluations=256 limit=120
while [ $# -gt 0 ]; do
  case $1 in
    --generations) generations=$2; shift 2 ;;
    --evaluations) evaluations=$2; shift 2 ;;
    --timeout) limit=$2; shift 2 ;;
    -*) echo "digests.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
build=${1:-build}
[ $# -gt 0 ] && shift
root=$(cd "$(dirname "$0")/.." && pwd)
run="$build/qd-run" archive="$build/qd-archive"
for tool in "$run" "$archive"; do
  [ -x "$tool" ] || { echo "digests.sh: $tool not built (cmake --build $build)" >&2; exit 2; }
done
configs=()
if [ $# -gt 0 ]; then
  for c in "$@"; do configs+=("$root/deploy/configs/$c"); done
else
  while IFS= read -r c; do configs+=("$c"); done < <(find "$root/deploy/configs" -name '*.pbtxt' | sort)
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
n=0
for cfg in "${configs[@]}"; do
  n=$((n + 1))
  name=${cfg#"$root"/deploy/configs/}
  echo "[$n/${#configs[@]}] $name" >&2
  rm -rf "$work/out"
  mkdir "$work/out"
  timeout -k 5 "$limit" "$run" "$cfg" --workers 2 --quiet --no-plot --out "$work/out" \
    --set "budget { max_generations: $generations max_evaluations: $evaluations }" >"$work/stdout" 2>"$work/stderr"
  code=$?
  if [ "$code" = 0 ]; then
    echo "$name $("$archive" info "$work/out/checkpoint.pb" | sed -n 's/^state digest: //p')"
  elif [ "$code" = 124 ] || [ "$code" = 137 ]; then
    echo "$name timeout"
  else
    echo "$name exit $code $(tail -1 "$work/stderr")"
  fi
done
