#!/usr/bin/env bash
# Every program: --help works; bad input gives exit code 2 and a message naming the problem.
source "$(dirname "$0")/lib.sh"

for bin in "$QD_MASTER" "$QD_WORKER" "$QD_RUN" "$QD_ARCHIVE"; do
  expect_exit 0 "$bin" --help
  grep -q "usage:" "$WORK/stdout" || fail "$bin --help prints no usage"
  expect_exit 2 "$bin" --no-such-flag
  expect_stderr "unknown option --no-such-flag"
done

cfg="$WORK/good.pbtxt"
cat >"$cfg" <<'CFG'
task { name: "arm" arm { dof: 4 } }
archive { grid { shape: [8, 8] } }
emitter { map_elites { batch_size: 16 } }
budget { max_evaluations: 64 }
CFG

printf 'task { name: "arm" }\narchive { gird { shape: [8, 8] } }\n' >"$WORK/typo.pbtxt"
expect_exit 2 "$QD_RUN" "$WORK/typo.pbtxt" --out "$WORK/o"
expect_stderr "typo.pbtxt:2:"
expect_stderr "gird"

expect_exit 2 "$QD_RUN" "$WORK/missing.pbtxt"
expect_stderr "missing.pbtxt: cannot open config file"

expect_exit 2 "$QD_RUN" "$cfg" --set 'task { name: "nope" }' --out "$WORK/o"
expect_stderr "unknown task 'nope'"

expect_exit 2 "$QD_MASTER" "$cfg" --set 'archive { grid { shape: [8, 8, 8] } }' --out "$WORK/o"
expect_stderr "descriptor dimensions"

# Task plugins: a missing file, a library that is not a plugin or speaks another ABI, a
# plugin's task without --plugin, parameters the plugin refuses; a task that hangs.
: "${QD_FAULTY_PLUGIN:?}" "${QD_PLUGIN_DIR:?}"
printf 'task { name: "faulty" plugin { parameters: "fault=none" } }\narchive { grid { shape: [4, 4] } }\nemitter { map_elites { batch_size: 16 } }\nbudget { max_evaluations: 64 }\n' >"$WORK/plugin.pbtxt"
for bin in "$QD_RUN" "$QD_MASTER"; do
  expect_exit 2 "$bin" "$WORK/plugin.pbtxt" --plugin "$WORK/nope.so" --out "$WORK/o"
  expect_stderr "--plugin $WORK/nope.so: no such file"
  expect_exit 2 "$bin" "$WORK/plugin.pbtxt" --plugin "$QD_PLUGIN_DIR/libfaulty_task_other_abi.so" --out "$WORK/o"
  expect_stderr "built for task plugin ABI version 999, this program speaks version 1"
  expect_exit 2 "$bin" "$WORK/plugin.pbtxt" --out "$WORK/o"
  expect_stderr "unknown task 'faulty'"
  expect_stderr "a plugin's task is known once --plugin LIB loads it"
  expect_exit 2 "$bin" "$WORK/plugin.pbtxt" --plugin "$QD_FAULTY_PLUGIN" \
    --set 'task { plugin { parameters: "fault=sometimes" } }' --out "$WORK/o"
  expect_stderr "refuses task.plugin.parameters \"fault=sometimes\": bad parameter 'fault=sometimes'"
done
# A plugin task's checkpoint resumes only with the build of the plugin that wrote it.
: "${QD_FAULTY_PLUGIN_V2:?}"
expect_exit 0 "$QD_RUN" "$WORK/plugin.pbtxt" --plugin "$QD_FAULTY_PLUGIN" --out "$WORK/plugin_run" --quiet --no-plot
expect_exit 2 "$QD_RUN" --resume "$WORK/plugin_run/checkpoint.pb" --plugin "$QD_FAULTY_PLUGIN_V2" --out "$WORK/o2"
expect_stderr "written with task 'faulty@1', this program has 'faulty@2': resume with the build of the plugin that made it"
expect_exit 2 "$QD_ARCHIVE" info "$WORK/plugin_run/checkpoint.pb"
expect_stderr "unknown task 'faulty'"
expect_exit 0 "$QD_ARCHIVE" info "$WORK/plugin_run/checkpoint.pb" --plugin "$QD_FAULTY_PLUGIN"
expect_exit 2 "$QD_WORKER" --plugin "$QD_PLUGIN_DIR/libfaulty_task_no_entry.so"
expect_stderr "not a qdfleet task plugin"
expect_exit 2 "$QD_WORKER" --plugin "$QD_SOURCE_DIR/README.md"
expect_stderr "cannot load it as a shared library"
expect_exit 3 "$QD_RUN" "$WORK/plugin.pbtxt" --plugin "$QD_FAULTY_PLUGIN" --set 'task { plugin { parameters: "fault=hang" } }' \
  --unit-timeout 1 --out "$WORK/hang" --quiet
expect_stderr "more than --unit-timeout 1"
expect_stderr "the run resumes from its last checkpoint"

# The deep-RL emitters need a Markov decision process: not the arm, not the open-loop hexapod.
for bin in "$QD_RUN" "$QD_MASTER"; do
  expect_exit 2 "$bin" "$QD_SOURCE_DIR/deploy/configs/arm.pbtxt" --set 'emitter { pga_me { } }' --out "$WORK/o"
  expect_stderr "emitter.pga_me needs a task that is a Markov decision process"
done
expect_exit 2 "$QD_RUN" "$QD_SOURCE_DIR/deploy/configs/hexapod_omni.pbtxt" --set 'emitter { pga_me { } }' --out "$WORK/o"
expect_stderr "task 'hexapod_omni' is not"
expect_exit 2 "$QD_MASTER" "$QD_SOURCE_DIR/deploy/configs/hexapod_omni.pbtxt" --set 'emitter { qd_pg { } }' --out "$WORK/o"
expect_stderr "emitter.qd_pg needs a task that is a Markov decision process"

expect_exit 2 "$QD_RUN" "$cfg" --set 'budget { max_evaluations: 0 }' --out "$WORK/o"
expect_stderr "budget"
# Environment steps need episodes to count.
expect_exit 2 "$QD_MASTER" "$QD_SOURCE_DIR/deploy/configs/arm.pbtxt" --set 'budget { max_environment_steps: 1000 }' --out "$WORK/o"
expect_stderr "budget.max_environment_steps: task 'arm' runs no episodes"

expect_exit 2 "$QD_RUN" "$cfg" --set 'emitter { map_elites { batch_size: x } }'
expect_stderr "--set #1:1:"

echo "not a checkpoint" >"$WORK/bad.pb"
expect_exit 2 "$QD_RUN" --resume "$WORK/bad.pb" --out "$WORK/o"
expect_stderr "bad.pb"
expect_exit 2 "$QD_ARCHIVE" info "$WORK/nonexistent.pb"
expect_stderr "cannot open checkpoint"

expect_exit 2 "$QD_RUN" "$cfg" --workers 0
expect_stderr "--workers"
expect_exit 2 "$QD_WORKER" --threads abc
expect_stderr "--threads"

# The CUDA back-end: another device, a task without a kernel, a machine without a usable
# device (or a build without the back-end) are refused at start-up.
expect_exit 2 "$QD_RUN" "$cfg" --device tpu --out "$WORK/o"
expect_stderr "--device must be cpu or cuda, got 'tpu'"
expect_exit 2 "$QD_RUN" "$QD_SOURCE_DIR/deploy/configs/hexapod_omni.pbtxt" --device cuda --out "$WORK/o"
expect_stderr "--device cuda: task 'hexapod_omni' has no CUDA kernel"
expect_exit 2 "$QD_RUN" "$QD_SOURCE_DIR/deploy/configs/arm_noisy.pbtxt" --device cuda --out "$WORK/o"
expect_stderr "--device cuda: the noisy arm"
set +e
"$QD_RUN" "$cfg" --device cuda --out "$WORK/cuda" --quiet --no-plot >"$WORK/stdout" 2>"$WORK/stderr"
got=$?
set -e
if [ "$got" = 0 ]; then  # a machine with a device: the run completes on it
  grep -q '"completed":true' "$WORK/stdout" || fail "qd-run --device cuda: $(cat "$WORK/stdout")"
else
  [ "$got" = 2 ] || fail "qd-run --device cuda without a device: exit $got, want 2: $(cat "$WORK/stderr")"
  grep -Eq "qd-run: error: --device cuda: (this build has no CUDA back-end|no usable CUDA device|no CUDA device)" \
    "$WORK/stderr" || fail "qd-run --device cuda without a device: $(cat "$WORK/stderr")"
  expect_exit 2 "$QD_WORKER" --device cuda
  expect_stderr "qd-worker: error: --device cuda: "
fi

# The effective config prints with defaults filled in.
expect_exit 0 "$QD_RUN" "$cfg" --print-config
grep -q "batch_size: 16" "$WORK/stdout" || fail "--print-config lacks the batch size"
echo "cli_errors: ok"
