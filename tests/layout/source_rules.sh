#!/usr/bin/env bash
# The tree's own rules, checked over the sources (README "Layout"):
#  * master/ and worker/ never include each other, and common/ and proto/ include neither:
#    code both sides run lives under common/; the programs that are both sides at once
#    (deploy/embedded, deploy/python) are the only place that includes both;
#  * no source file is longer than 500 lines unless its first 20 lines say why, in a line
#    holding "longer than 500 lines";
#  * every algorithm (a line "// EmitterConfig.kind: Message name = N;" in proto/emitters/)
#    has a resume check in tests/emitters/: a call expect_resumes_exactly("name", ...);
#  * a code block of the docs (README.md, docs/, deploy/) marked "<!-- excerpt: PATH -->" on
#    the line before its fence is a run of PATH's lines, indentation of the block apart: the
#    recipes show the code as it is.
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

while IFS= read -r member; do
  if ! grep -qsF "expect_resumes_exactly(\"$member\"" tests/emitters/*_test.cc; then
    echo "FAIL: the algorithm '$member' has no resume check: call expect_resumes_exactly(\"$member\", settings) in its test"
    bad=1
  fi
done < <(grep -hsE '^// EmitterConfig\.kind: ' proto/emitters/*.proto | sed -E 's#^// EmitterConfig\.kind: *[A-Za-z0-9_.]+ ([a-z0-9_]+) .*#\1#')

# excerpt_found BLOCK SOURCE: whether BLOCK's lines are a run of SOURCE's lines.
excerpt_found() {
  awk 'NR == FNR { b[++nb] = $0; next } { s[++ns] = $0 }
       END { for (i = 1; i + nb - 1 <= ns; ++i) { j = 1; while (j <= nb && s[i + j - 1] == b[j]) ++j; if (j > nb) exit 0 }
             exit 1 }' "$1" "$2"
}
excerpts=$(mktemp -d)
trap 'rm -rf "$excerpts"' EXIT
while IFS= read -r doc; do
  # Each marked block into its own file; an index line "FILE DOC:LINE PATH" for each.
  awk -v dir="$excerpts" -v doc="$doc" '
    state == 0 && match($0, /<!-- excerpt: [^ ]+ -->/) {
      path = substr($0, RSTART + 14, RLENGTH - 18); at = FNR; state = 1; next }
    state == 1 { if ($0 ~ /^ *```/) { indent = match($0, /[^ ]/) - 1; n++; out = dir "/" n; printf "" > out
                                       print out, doc ":" at, path >> (dir "/index"); state = 2; next }
                 print dir "/none", doc ":" at, path >> (dir "/index"); state = 0 }
    state == 2 { if ($0 ~ /^ *```/) { close(out); state = 0; next }
                 print substr($0, indent + 1) >> out }' "$doc"
done < <(find README.md docs deploy -name '*.md' 2>/dev/null | sort)
if [ -f "$excerpts/index" ]; then
  while read -r block where path; do
    if [ ! -f "$block" ]; then
      echo "FAIL: $where: the excerpt of $path is not followed by a code block"
      bad=1
    elif [ ! -f "$path" ]; then
      echo "FAIL: $where: an excerpt of $path, which does not exist"
      bad=1
    elif ! excerpt_found "$block" "$path"; then
      echo "FAIL: $where: the excerpt is not $path's code as it is (copy it again from the file)"
      bad=1
    fi
  done <"$excerpts/index"
fi

[ "$bad" = 0 ] && echo "source rules: ok ($(sources master worker common proto deploy tests | wc -l) files)"
exit "$bad"
