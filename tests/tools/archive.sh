#!/usr/bin/env bash
# qd-archive on checkpoints of real runs (a grid and a CVT archive): info, CSV and NPY
# exports that hold exactly the checkpoint's elites, and plots / curves that are real PNGs of
# the expected size, not blank.
source "$(dirname "$0")/../integration/lib.sh"
source "$(dirname "$0")/tools_lib.sh"

cat >"$WORK/grid.pbtxt" <<'CFG'
name: "tools_grid"
seed: 5
task { name: "arm" arm { dof: 12 } }
archive { grid { shape: [20, 16] } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 6000 }
CFG
cat >"$WORK/cvt.pbtxt" <<'CFG'
name: "tools_cvt"
seed: 6
task { name: "arm" arm { dof: 12 } }
archive { cvt { cells: 200 samples: 4000 } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 4000 }
CFG

for kind in grid cvt; do
  expect_exit 0 "$QD_RUN" "$WORK/$kind.pbtxt" --workers 2 --out "$WORK/$kind" --quiet
  cp="$WORK/$kind/checkpoint.pb"
  expect_exit 0 "$QD_ARCHIVE" info "$cp"
  filled=$(sed -n 's/^filled: //p' "$WORK/stdout")
  [ -n "$filled" ] && [ "$filled" -gt 10 ] || fail "$kind: filled '$filled'"
  for f in digest "state digest" generation epoch evaluations; do grep -q "^$f: " "$WORK/stdout" || fail "info lacks $f"; done

  # Exports: one row per filled cell, equal to the checkpoint bit for bit.
  expect_exit 0 "$QD_ARCHIVE" export "$cp" --format csv --out "$WORK/$kind.csv"
  grep -q "$filled rows" "$WORK/stdout" || fail "export summary: $(cat "$WORK/stdout")"
  [ "$(($(wc -l <"$WORK/$kind.csv") - 1))" = "$filled" ] || fail "$kind.csv rows != filled ($filled)"
  expect_exit 0 "$QD_ARCHIVE" export "$cp" --format csv --genotypes --out "$WORK/${kind}_g.csv"
  expect_exit 0 "$QD_ARCHIVE" export "$cp" --format npy --out "$WORK/$kind.npy"
  expect_exit 0 "$QD_ARCHIVE" export "$cp" --format npy --genotypes --out "$WORK/${kind}_g.npy"
  expect_exit 0 "$QD_ARCHIVE_CHECK" "$cp" --csv "$WORK/$kind.csv" --csv "$WORK/${kind}_g.csv" \
    --npy "$WORK/$kind.npy" --npy "$WORK/${kind}_g.npy"
  grep -q "with genotypes" "$WORK/stdout" || fail "genotype columns not checked"
  expect_exit 0 "$QD_ARCHIVE" export "$cp" --out -
  cmp -s "$WORK/stdout" "$WORK/$kind.csv" || fail "--out - differs from the CSV file"
  expect_exit 2 "$QD_ARCHIVE" export "$cp" --format xml
  expect_stderr "--format"

  # Plots.
  expect_exit 0 "$QD_ARCHIVE" plot "$cp" --out "$WORK/$kind.png"
  expect_png "$WORK/$kind.png" 770 686
  expect_exit 0 "$QD_ARCHIVE" curves "$WORK/$kind/metrics.csv" --out "$WORK/${kind}_curves.png"
  expect_png "$WORK/${kind}_curves.png" 860 706 3
  # What qd-run draws at the end of a run.
  expect_png "$WORK/$kind/archive.png" 770 686
  expect_png "$WORK/$kind/curves.png" 860 706 3
done

# The documented numpy / pandas loading, where they are installed.
py=""
for candidate in python3 /usr/bin/python3; do
  if command -v "$candidate" >/dev/null && "$candidate" -c 'import numpy' 2>/dev/null; then py=$candidate; break; fi
done
if [ -n "$py" ]; then
  "$py" - "$WORK/grid.npy" "$WORK/grid.csv" "$WORK/grid_g.npy" <<'PY' || fail "numpy cannot load the exports"
import sys, numpy as np
a = np.load(sys.argv[1])
c = np.loadtxt(sys.argv[2], delimiter=",", skiprows=1)
g = np.load(sys.argv[3])
assert a.dtype == np.float64 and a.ndim == 2 and a.shape[1] == 4, a.shape
assert np.array_equal(a, c), "npy and csv differ"
assert g.shape[0] == a.shape[0] and g.shape[1] == 4 + 12 and np.array_equal(g[:, :4], a)
assert np.all(np.diff(a[:, 0]) > 0)
print("numpy: ok", a.shape)
PY
fi
echo "archive: ok (grid and cvt: info, csv, npy, plot, curves)"
# Reported as skipped (which deploy/test.sh refuses unless told), never as passed.
[ -n "$py" ] || skip "numpy not installed (python3-numpy): the numpy loading check did not run"
