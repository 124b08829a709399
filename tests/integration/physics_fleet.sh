#!/usr/bin/env bash
# Every shipped physics config (seven tasks and their uncertain variants) through a real
# qd-master and two qd-worker processes over udpm in a private network namespace, cut to a
# few short episodes: the exact evaluation count, and the same archive as qd-run. Then
# MEMES on ant_uni the same way: 26 KB policies whose samples travel as noise seeds.
source "$(dirname "$0")/lib.sh"
enter_private_netns "$@"

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
short='budget { max_evaluations: 24 } task { robot { episode_length: 10 } } archive { cvt { samples: 2000 } } scheduler { unit_size: 3 } output { checkpoint_every: 0 }'
run_both() {  # name config set-fragment
  local name=$1 cfg=$2 set=$3
  # The CVT fragment only applies to CVT configs; grid configs keep their grid.
  grep -q "cvt" "$cfg" || set=${set/archive \{ cvt \{ samples: 2000 \} \}/}
  PIDS=()
  for i in 1 2; do
    timeout 120 "$QD_WORKER" --lcm-url "$url" --threads 1 --id "$name-w$i" --exit-on-done --quiet &
    PIDS+=("$!")
  done
  expect_exit 0 timeout 120 "$QD_MASTER" "$cfg" --lcm-url "$url" --out "$WORK/$name-fleet" \
    --quiet --no-plot --set "$set"
  cp "$WORK/stdout" "$WORK/$name.json"
  # They leave on the master's final STATUS; bounded in case one missed it.
  wait_pids 5 "${PIDS[@]}"
  stop_pids "${PIDS[@]}"
  expect_exit 0 "$QD_RUN" "$cfg" --workers 2 --out "$WORK/$name-run" --quiet --no-plot --set "$set"
  [ "$(digest_of "$WORK/$name-fleet/checkpoint.pb")" = "$(digest_of "$WORK/$name-run/checkpoint.pb")" ] \
    || fail "$name: the fleet's archive differs from qd-run's"
}

tasks=0
for cfg in "$QD_SOURCE_DIR"/deploy/configs/*.pbtxt; do
  name=$(basename "$cfg" .pbtxt)
  grep -q 'robot {' "$cfg" || grep -q 'name: "hexapod_omni"' "$cfg" || continue
  case $name in memes_*) continue ;; esac
  run_both "$name" "$cfg" "$short"
  [ "$(json_field "$WORK/$name.json" evaluations)" = 24 ] || fail "$name: $(cat "$WORK/$name.json")"
  # Every episode's steps counted: 24 episodes of at most 10 steps.
  steps=$(json_field "$WORK/$name.json" environment_steps)
  [ "$steps" -ge 24 ] && [ "$steps" -le 240 ] || fail "$name: $steps environment steps: $(cat "$WORK/$name.json")"
  tasks=$((tasks + 1))
done
[ "$tasks" -ge 14 ] || fail "only $tasks physics configs found"

# A budget of environment steps: 4 ten-step halfcheetah episodes a generation (40 steps;
# halfcheetah never ends early) and a budget of 95 end the run at the first generation
# boundary past it, the third.
steps='budget { max_environment_steps: 95 } task { robot { episode_length: 10 } } emitter { map_elites { batch_size: 4 } } scheduler { unit_size: 2 } output { checkpoint_every: 0 }'
run_both halfcheetah_steps "$QD_SOURCE_DIR/deploy/configs/halfcheetah_uni.pbtxt" "$steps"
[ "$(json_field "$WORK/halfcheetah_steps.json" environment_steps)" = 120 ] &&
  [ "$(json_field "$WORK/halfcheetah_steps.json" evaluations)" = 12 ] ||
  fail "environment-step budget: $(cat "$WORK/halfcheetah_steps.json")"
"$QD_ARCHIVE" info "$WORK/halfcheetah_steps-fleet/checkpoint.pb" | grep -qx "environment steps: 120" ||
  fail "qd-archive info does not say the environment steps"

# Five generations: ES steps taken from samples the workers rebuilt, means offered and
# (MEMES-all) samples offered, all through the wire, equal to qd-run's.
memes='budget { max_generations: 5 } task { robot { episode_length: 10 } } output { checkpoint_every: 0 } emitter { memes { emitters: 4 es { population: 16 }'
run_both memes_ant_uni "$QD_SOURCE_DIR/deploy/configs/memes_ant_uni.pbtxt" "$memes } }"
[ "$(json_field "$WORK/memes_ant_uni.json" evaluations)" = 340 ] || fail "memes: $(cat "$WORK/memes_ant_uni.json")"
[ "$(json_field "$WORK/memes_ant_uni.json" paper_evaluations)" = 320 ] || fail "memes: $(cat "$WORK/memes_ant_uni.json")"
run_both memes_all_ant_uni "$QD_SOURCE_DIR/deploy/configs/memes_ant_uni.pbtxt" "$memes offer_samples: true } }"
filled=$("$QD_ARCHIVE" info "$WORK/memes_all_ant_uni-fleet/checkpoint.pb" | sed -n 's/^filled: //p')
# 5 generations of 4 means fill at most 20 cells: more means samples entered the archive.
[ "$filled" -gt 20 ] || fail "MEMES-all: only $filled cells, the samples did not reach the archive"
bytes=$(json_field "$WORK/memes_ant_uni.json" work_bytes_per_eval)
awk -v b="$bytes" 'BEGIN { exit !(b < 26000 / 4) }' || fail "MEMES sent $bytes bytes per evaluation"
echo "physics_fleet: ok ($tasks physics configs; MEMES on ant_uni at $bytes bytes per evaluation; MEMES-all $filled cells)"
