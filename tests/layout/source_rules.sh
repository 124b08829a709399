#!/usr/bin/env bash
# The tree's own rules, checked over the sources (README "Layout"):
#  * master/ and worker/ never include each other, and common/ and proto/ include neither:
#    code both sides run lives under common/; the programs that are both sides at once
#    (deploy/embedded, deploy/python) are the only place that includes both;
#  * no source file is longer than 500 lines unless its first 20 lines say why, in a line
#    holding "longer than 500 lines".
# Usage: source_rules.sh [SOURCE_DIR] (default: the repository this script is in).
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/../.." && pwd)}
cd "$root"
bad=0
sources() { find "$@" -type f \( -name '*.h' -o -name '*.cc' -o -name '*.cu' -o -name '*.cuh' \) | sort; }

# crossing DIR FORBIDDEN_PREFIX...: every #include in DIR naming one of the prefixes.
crossing() {
  local dir=$1
  shift
  local pattern
  pattern=$(printf '%s|' "$@")
  sources "$dir" | xargs -r grep -HnE "^[[:space:]]*#[[:space:]]*include[[:space:]]*\"(${pattern%|})/" || true
}
check_includes() {
  local dir=$1 found
  shift
  found=$(crossing "$dir" "$@")
  if [ -n "$found" ]; then
    echo "FAIL: $dir/ includes $*/ (move what both sides need under common/):"
    echo "$found" | sed 's/^/  /'
    bad=1
  fi
}
check_includes master worker
check_includes worker master
check_includes common master worker
check_includes proto master worker

while IFS= read -r file; do
  lines=$(wc -l <"$file")
  if [ "$lines" -gt 500 ] && ! head -20 "$file" | grep -qi "longer than 500 lines"; then
    echo "FAIL: $file has $lines lines: split it, or say at its top why it is longer than 500 lines"
    bad=1
  fi
done < <(sources master worker common proto deploy tests; find master worker common proto deploy tests -type f \( -name '*.proto' -o -name '*.py' -o -name '*.sh' \) | sort)

[ "$bad" = 0 ] && echo "source rules: ok ($(sources master worker common proto deploy tests | wc -l) files)"
exit "$bad"
