#!/usr/bin/env bash
# Every operator tool and deploy script: --help works and exits 0; bad input exits 2 with a
# message naming the problem.
source "$(dirname "$0")/../integration/lib.sh"
source "$(dirname "$0")/tools_lib.sh"

for bin in "$QD_ARCHIVE" "$QD_TOP" "$QD_LOG"; do
  expect_exit 0 "$bin" --help
  grep -q "usage:" "$WORK/stdout" || fail "$bin --help prints no usage"
  expect_exit 2 "$bin" --no-such-flag
  expect_stderr "unknown option --no-such-flag"
done
expect_exit 0 "$QD_ARCHIVE" --help
for word in info export plot curves npy; do grep -q "$word" "$WORK/stdout" || fail "qd-archive --help lacks $word"; done

expect_exit 2 "$QD_ARCHIVE" frobnicate x
expect_stderr "expected 'info CHECKPOINT'"
expect_exit 2 "$QD_ARCHIVE" export "$WORK/none.pb"
expect_stderr "cannot open checkpoint"
expect_exit 2 "$QD_ARCHIVE" curves "$WORK/none.csv"
expect_stderr "cannot open metrics file"
printf 'generation,evaluations\n1,2\n' >"$WORK/short.csv"
expect_exit 2 "$QD_ARCHIVE" curves "$WORK/short.csv" --out "$WORK/c.png"
expect_stderr "no column 'loop_s'"

expect_exit 2 "$QD_LOG" "$WORK/none.lcmlog"
expect_stderr "cannot open LCM log file"
expect_exit 2 "$QD_LOG"
expect_stderr "expected one LOGFILE"
expect_exit 2 "$QD_LOG" x --channel '('
expect_stderr "--channel"
expect_exit 2 "$QD_TOP" --interval 0
expect_stderr "--interval"
expect_exit 2 "$QD_TOP" --log "$WORK/none.lcmlog"
expect_stderr "cannot open LCM log file"

# Deploy scripts: help, and shell syntax.
d="$QD_SOURCE_DIR/deploy"
for s in "$d/lcm-spy.sh" "$d"/multihost/{run-master,run-worker,firewall,check-multicast}.sh; do
  [ -f "$s" ] || fail "missing $s"
  bash -n "$s" || fail "syntax error in $s"
  expect_exit 0 bash "$s" --help
  grep -q "usage:" "$WORK/stdout" || fail "$s --help prints no usage"
done
bash -n "$d/slurm/qdfleet.sbatch" || fail "syntax error in the Slurm script"
for unit in "$d/systemd/qd-worker@.service" "$d/systemd/qd-master.service"; do
  grep -q '^ExecStart=' "$unit" || fail "$unit has no ExecStart"
done
echo "help: ok"
