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
t=$(tree unchecked_algorithm)
mkdir -p "$t/proto/emitters" "$t/tests/emitters"
printf '// EmitterConfig.kind: Foo foo = 11;\nmessage Foo {}\n' >"$t/proto/emitters/foo.proto"
printf 'TEST(Foo, Resumes) { expect_resumes_exactly("bar", kBar); }\n' >"$t/tests/emitters/foo_test.cc"
refused "$t" "algorithm 'foo' has no resume check"
printf 'TEST(Foo, Resumes) { expect_resumes_exactly("foo", kFoo); }\n' >"$t/tests/emitters/foo_test.cc"
bash "$here/source_rules.sh" "$t" >/dev/null || fail "refused an algorithm with its resume check"
t=$(tree excerpts)
printf 'int a = 1;\nint b = 2;\nint c = 3;\n' >"$t/master/x.cc"
printf 'Intro\n<!-- excerpt: master/x.cc -->\n   ```cpp\n   int b = 2;\n   int c = 3;\n   ```\n' >"$t/README.md"
bash "$here/source_rules.sh" "$t" >/dev/null || fail "refused an indented excerpt that is a run of its file"
printf '<!-- excerpt: master/x.cc -->\n```cpp\nint a = 1;\nint c = 3;\n```\n' >"$t/README.md"
refused "$t" "README.md:1: the excerpt is not master/x.cc"
printf '<!-- excerpt: master/y.cc -->\n```cpp\nint a = 1;\n```\n' >"$t/README.md"
refused "$t" "an excerpt of master/y.cc, which does not exist"

bash "$here/source_rules.sh"

# The README's recipe for an algorithm is random search: four places name it, no other file.
root=$(cd "$here/../.." && pwd)
named=$(cd "$root" && grep -rlE 'random_search|RandomSearch' master worker common proto deploy tests CMakeLists.txt |
        grep -v '\.md$' | grep -v '^tests/layout/source_rules_test.sh$' | sort | tr '\n' ' ')
four="master/emitters/random_search.cc master/emitters/random_search.h master/emitters/registry.cc proto/emitters/random_search.proto tests/emitters/random_search_test.cc "
[ "$named" = "$four" ] || fail "random search is named in: $named (the recipe's four places: $four)"
echo "random search: four places"
