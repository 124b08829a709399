#!/usr/bin/env bash
# qd-run against MAP-Elites written from its definitions alone (map_elites_arm.py: the arm,
# uniform selection, Gaussian mutation, batch insertion and the documented random numbers,
# no qdfleet code): small, fully specified runs must end with the same cells, and fitness and
# descriptors equal to float rounding.
source "$(dirname "$0")/../integration/lib.sh"
py=$(command -v python3 || command -v /usr/bin/python3) || fail "no python3"

check() {  # check SEED DOF SHAPE0 SHAPE1 BATCH SIGMA GENERATIONS
  local name="s$1_d$2_$3x$4"
  cat >"$WORK/$name.pbtxt" <<CFG
name: "golden"
seed: $1
task { name: "arm" arm { dof: $2 } }
archive { grid { shape: [$3, $4] } }
emitter { map_elites { batch_size: $5 gaussian { sigma: $6 } } }
budget { max_evaluations: $(($5 * $7)) }
output { checkpoint_every: 0 }
CFG
  expect_exit 0 "$QD_RUN" "$WORK/$name.pbtxt" --workers 2 --out "$WORK/$name" --quiet --no-plot
  expect_exit 0 "$QD_ARCHIVE" export "$WORK/$name/checkpoint.pb" --format csv --out "$WORK/$name.csv"
  "$py" "$QD_SOURCE_DIR/tests/golden/map_elites_arm.py" "$@" >"$WORK/$name.ref.csv"
  [ "$(wc -l <"$WORK/$name.csv")" = "$(wc -l <"$WORK/$name.ref.csv")" ] \
    || fail "$name: $(($(wc -l <"$WORK/$name.csv") - 1)) elites, the reference has $(($(wc -l <"$WORK/$name.ref.csv") - 1))"
  paste -d, "$WORK/$name.csv" "$WORK/$name.ref.csv" | awk -F, -v name="$name" '
    function abs(x) { return x < 0 ? -x : x }
    NR > 1 {
      if ($1 != $5) { print name ": cell " $1 " where the reference has " $5; bad = 1; exit }
      if (abs($2 - $6) > 1e-6 || abs($3 - $7) > 1e-5 || abs($4 - $8) > 1e-5) {
        print name ": cell " $1 ": " $2 " " $3 " " $4 " against " $6 " " $7 " " $8; bad = 1; exit
      }
    }
    END { exit bad }' || fail "the archive differs from the reference"
  echo "golden $name: $(($(wc -l <"$WORK/$name.csv") - 1)) elites as the reference"
}

check 7 8 8 8 16 0.05 30
check 11 20 10 6 32 0.1 40
check 3 3 5 5 8 0.2 60
echo "golden: ok"
