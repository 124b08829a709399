#!/usr/bin/env bash
# source_rules.sh over small trees that break each rule (each must be refused, naming the
# file), then over this repository (which must keep them).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

tree() {  # tree NAME: an empty tree with the six folders
  mkdir -p "$work/$1"/{master,worker,common,proto,deploy,tests}
  echo "$work/$1"
}
refused() {  # refused TREE WHAT: the checker must fail on TREE and name WHAT
  local out
  if out=$(bash "$here/source_rules.sh" "$1"); then fail "accepted a tree with $2"; fi
  echo "$out" | grep -q "$2" || fail "the refusal does not name $2: $out"
}

t=$(tree crossing)
printf '#include "master/run/master.h"\n' >"$t/worker/w.cc"
refused "$t" "worker/w.cc"
t=$(tree common_up)
printf '  #  include "worker/worker.h"\n' >"$t/common/c.h"
refused "$t" "common/c.h"
t=$(tree long)
seq 501 | sed 's#^#// #' >"$t/master/long.cc"
refused "$t" "master/long.cc has 501 lines"
t=$(tree long_with_reason)
{ echo "// Longer than 500 lines: one table."; seq 520 | sed 's#^#// #'; } >"$t/master/long.cc"
printf '#include "common/rng.h"\n' >"$t/worker/w.cc"
bash "$here/source_rules.sh" "$t" >/dev/null || fail "refused a long file that says why, or an include of common/"

bash "$here/source_rules.sh"
