#!/usr/bin/env bash
# The fault-injection suite: one case per run (faults.sh CASE). Real qd-master and qd-worker
# processes in a private network namespace. Every case must complete with the exact
# evaluation count and an archive bit-identical to a fault-free qd-run with the same seed.
source "$(dirname "$0")/lib.sh"
case_name=${1:?usage: faults.sh [pga_me_|qd_pg_|pbt_me_|cma_me_|refs_][workers_]CASE}
enter_private_netns "$@"
: "${QD_INJECT:?}"

url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
cfg="$WORK/faults.pbtxt"
# *_workers_*: the policy-gradient children are computed on the workers as well, or
# (pbt_me_workers_*) the agents are trained on the workers as well (the reference does it all
# on its master's threads: the archives and agents must still be equal).
fleet_set=()
if [[ $case_name == pbt_me_workers_* ]]; then
  fleet_set=(--set 'scheduler { agents_on_workers: true }')
  case_name=${case_name/workers_/}
elif [[ $case_name == *_workers_* ]]; then
  fleet_set=(--set 'scheduler { policy_gradients_on_workers: true }')
  case_name=${case_name/workers_/}
fi
if [[ $case_name == pbt_me_* ]]; then
  # The same case for PBT-ME: exploring episodes (units with exploration scales) whose
  # transitions feed the agents' own buffers, agents trained on the master between
  # generations, and (kill_master) agents and their buffers through a checkpoint. The digest
  # holds every agent's networks, moments, hyperparameters and buffer, and the elites' genes.
  # With the agents trained on the workers, training takes most of each iteration (400 steps),
  # so a worker or master killed at a random moment most likely dies holding agents; the loss
  # case needs only train units to lose, and trains 40 steps.
  case_name=${case_name#pbt_me_}
  steps=10
  if [ ${#fleet_set[@]} -gt 0 ]; then
    steps=400
    [[ $case_name == loss* ]] && steps=40
  fi
  cat >"$cfg" <<CFG
name: "faults_pbt_me"
seed: 21
task { name: "halfcheetah_uni" robot { episode_length: 10 hidden_sizes: [8, 8] policy_head: TANH_GAUSSIAN } }
archive { grid { shape: [5, 5] } }
emitter { pbt_me { agents { population: 6 training_steps: $steps exploration_episodes: 2 transitions_batch_size: 16
                            critic_hidden: [16, 16] replay_buffer_size: 2000 }
                   offspring: 6 worst_fraction: 0.2 best_fraction: 0.2 archive_fraction: 0.4 } }
budget { max_evaluations: 1500 }
scheduler { unit_size: 4 worker_timeout_s: 1.2 }
output { checkpoint_every: 20 progress_period_s: 0.2 }
CFG
  budget=1500
elif [[ $case_name == cma_me_* ]]; then
  # The same case for CMA-MAE: dense genotypes from a pool of CMA-ES emitters; (kill_master)
  # their distributions, turns and the cells' thresholds through a checkpoint. The digest
  # holds the emitter state.
  case_name=${case_name#cma_me_}
  cat >"$cfg" <<'CFG'
name: "faults_cma_me"
seed: 21
task { name: "sphere" function { dimensions: 20 } }
archive { grid { shape: [20, 20] } }
emitter { cma_me { pool_size: 4 batch_size: 12 emitters_per_generation: 3 archive_learning_rate: 0.1 min_threshold: 0 } }
budget { max_evaluations: 7200 }
scheduler { worker_timeout_s: 1.2 }
output { checkpoint_every: 20 progress_period_s: 0.2 }
CFG
  budget=7200
elif [[ $case_name == pga_me_* || $case_name == qd_pg_* ]]; then
  # The same case for the policy-gradient emitters: units that ask for trajectories, chunks
  # that get lost or come from a dead worker's unit, learners that must end as the
  # reference's (the digest holds the emitter state: networks, optimiser moments, buffer and,
  # for QD-PG, the state archive).
  learner='pg_training_steps: 5 critic_training_steps: 10 critic_hidden: [32, 32]
           transitions_batch_size: 32 replay_buffer_size: 2000'
  if [[ $case_name == pga_me_* ]]; then
    emitter="pga_me { batch_size: 20 learner { $learner } }"
  else
    emitter="qd_pg { quality_pg_batch_size: 7 diversity_pg_batch_size: 7 ga_batch_size: 6 learner { $learner } }"
  fi
  case_name=${case_name#pga_me_}
  case_name=${case_name#qd_pg_}
  cat >"$cfg" <<CFG
name: "faults_policy_gradient"
seed: 21
task { name: "ant_uni" robot { episode_length: 10 hidden_sizes: [8, 8] } }
archive { grid { shape: [4, 4, 4, 4] } }
emitter { $emitter }
budget { max_evaluations: 4000 }
# lease_floor_s also bounds how long the master waits for the workers' policy-gradient
# children (fleet_variation.h), which have no backup copies: short, so the loss cases stay
# within their time limit under the sanitizers. The evaluation units run on the defaults.
scheduler { unit_size: 4 lease_floor_s: 0.15 worker_timeout_s: 1.2 }
output { checkpoint_every: 20 progress_period_s: 0.2 }
CFG
  budget=4000
else
  # The arm of 30 genes; refs_*: the same case with genotypes large enough (1,024 genes) that,
  # by default, the children name their parents (scheduler.parent_references unset):
  # announcements lost, a worker that joins late, a resumed master's new epoch. The reference
  # (qd-run, in one process) sends its parents whole: the archives must still be equal.
  dof=30 budget=24000 refs=""
  if [[ $case_name == refs_* ]]; then
    case_name=${case_name#refs_}
    dof=1024 budget=12000 refs=1
  fi
  cat >"$cfg" <<CFG
name: "faults"
seed: 21
task { name: "arm" arm { dof: $dof } }
archive { cvt { cells: 128 samples: 4000 } }
emitter { map_elites { batch_size: 120 isoline { iso_sigma: 0.01 line_sigma: 0.2 } } }
budget { max_evaluations: $budget }
scheduler { worker_timeout_s: 1.2 }
output { checkpoint_every: 20 progress_period_s: 0.2 }
CFG
fi
extra=()
slow="delay_ms=10"

start_worker() {  # start_worker ID [QDFLEET_FAULTS]
  QDFLEET_FAULTS=${2:-$slow} "$QD_WORKER" --lcm-url "$url" --id "$1" --heartbeat 0.3 \
    --exit-on-done "${key[@]}" 2>"$WORK/$1.err" &
  PIDS+=("$!")
  eval "pid_$1=$!"
}

start_master() {  # start_master [qd-master args...]
  "$QD_MASTER" --lcm-url "$url" --out "$WORK/fleet" --quiet "${key[@]}" "$@" "${fleet_set[@]}" \
    >"$WORK/fleet.json" 2>"$WORK/master.err" &
  master_pid=$!
  PIDS+=("$master_pid")
}

wait_generation() {  # wait_generation N: until metrics.csv has N rows (at most 120 s, scaled)
  local deadline rows
  deadline=$(deadline_after 120)
  phase "waiting for generation $1"
  while before "$deadline"; do
    rows=0
    [ -f "$WORK/fleet/metrics.csv" ] && rows=$(($(wc -l <"$WORK/fleet/metrics.csv") - 1))
    [ "$rows" -ge "$1" ] && return 0
    kill -0 "$master_pid" 2>/dev/null || fail "master exited before generation $1: $(cat "$WORK/master.err")"
    sleep 0.05
  done
  fail "generation $1 not reached in $(scaled 120) s (at generation $rows)"
}

wait_master() {  # wait_master: the master must finish (at most 240 s, scaled) with exit 0
  local deadline
  deadline=$(deadline_after 240)
  phase "waiting for the master to finish"
  while before "$deadline"; do
    kill -0 "$master_pid" 2>/dev/null || break
    sleep 0.1
  done
  kill -0 "$master_pid" 2>/dev/null && fail "master did not finish in $(scaled 240) s: $(tail -c 1000 "$WORK/master.err")"
  set +e
  wait "$master_pid"
  local code=$?
  set -e
  [ "$code" = 0 ] || fail "master exit $code: $(cat "$WORK/master.err")"
}

check_result() {
  [ "$(json_field "$WORK/fleet.json" evaluations)" = "$budget" ] \
    || fail "evaluations: $(cat "$WORK/fleet.json")"
  [ "$(json_field "$WORK/fleet.json" quarantined)" = 0 ] || fail "quarantined candidates: $(cat "$WORK/fleet.json")"
  phase "the fault-free reference run"
  "$QD_RUN" "$cfg" --workers 2 --out "$WORK/reference" --quiet --no-plot "${extra[@]}" >/dev/null
  local want got
  want=$(digest_of "$WORK/reference/checkpoint.pb")
  got=$(digest_of "$WORK/fleet/checkpoint.pb")
  [ "$want" = "$got" ] || fail "archive $got differs from the fault-free reference $want"
  if [ ${#fleet_set[@]} -gt 0 ] && [ "$(json_field "$WORK/fleet.json" train_units)" != 0 ]; then
    # The same agents and archive when qd-run trains them on its own workers too.
    "$QD_RUN" "$cfg" --workers 2 --out "$WORK/embedded" --quiet --no-plot "${extra[@]}" "${fleet_set[@]}" >/dev/null
    [ "$(digest_of "$WORK/embedded/checkpoint.pb")" = "$want" ] || fail "qd-run with the agents on its workers differs"
    [ "$(json_field "$WORK/fleet.json" agents_trained_by_workers)" -ge 1 ] || fail "no agent came from a worker: $(cat "$WORK/fleet.json")"
    echo "faults/$case_name: agents trained $(json_field "$WORK/fleet.json" agents_trained_by_workers) by workers, $(json_field "$WORK/fleet.json" agents_trained_by_master) by the master ($(json_field "$WORK/fleet.json" agents_taken_over) of the workers' share), $(json_field "$WORK/fleet.json" train_stale) stale answers, $(json_field "$WORK/fleet.json" train_bytes_sent) bytes sent"
  elif [ ${#fleet_set[@]} -gt 0 ]; then
    [ "$(json_field "$WORK/fleet.json" pg_children_by_workers)" -ge 1 ] || fail "no child came from a worker: $(cat "$WORK/fleet.json")"
    echo "faults/$case_name: policy-gradient children $(json_field "$WORK/fleet.json" pg_children_by_workers) from workers, $(json_field "$WORK/fleet.json" pg_children_by_master) from the master, $(json_field "$WORK/fleet.json" pg_variation_stale) stale answers"
  fi
  if [ "${refs:-}" = 1 ]; then
    [ "$(json_field "$WORK/fleet.json" parents_as_recipes)" -gt 0 ] || fail "no parent went as a recipe: $(cat "$WORK/fleet.json")"
    echo "faults/$case_name: parents $(json_field "$WORK/fleet.json" parents_announced) whole, $(json_field "$WORK/fleet.json" parents_as_recipes) as recipes, $(json_field "$WORK/fleet.json" parents_repeated) sent again on request, $(json_field "$WORK/fleet.json" work_bytes_per_eval) work bytes per evaluation"
  fi
  echo "faults/$case_name: ok, $(sed -n 's/.*"units_reissued":\([0-9]*\).*"results_duplicate":\([0-9]*\).*"rejected":\({[^}]*}\).*/reissued \1, duplicates \2, rejected \3/p' "$WORK/fleet.json")"
}

key=()
case "$case_name" in
  kill_one_worker)  # kill -9 one of three workers mid-generation
    # Leases (5 s) outlast the liveness timeout (1.2 s): the dead worker's units come back
    # because it was found dead, never because a lease ran out first on a loaded machine.
    extra=(--set 'scheduler { lease_floor_s: 5 }')
    start_worker w1; start_worker w2; start_worker w3
    start_master "$cfg" "${extra[@]}"
    wait_generation 60
    kill -9 "$pid_w2"
    wait_master
    # The kill happened: one worker was forgotten for silence and its units went to others.
    [ "$(json_field "$WORK/fleet.json" workers_lost)" = 1 ] || fail "want exactly one worker lost: $(cat "$WORK/fleet.json")"
    # Its evaluation units went to the others: as backup copies once they were late, or when
    # it was forgotten; or (killed while the policy-gradient children were out) the master
    # computed its share of them when their lease ran out.
    taken=$(( $(json_field "$WORK/fleet.json" pg_children_taken_over) + $(json_field "$WORK/fleet.json" agents_taken_over) ))
    [ $(( $(json_field "$WORK/fleet.json" units_reissued_worker_lost) + $(json_field "$WORK/fleet.json" units_backed_up) + taken )) -ge 1 ] \
      || fail "the dead worker's units were not re-issued: $(cat "$WORK/fleet.json")" ;;
  kill_all_workers)  # all workers die, new ones take over
    start_worker w1; start_worker w2
    start_master "$cfg"
    wait_generation 60
    kill -9 "$pid_w1" "$pid_w2"
    sleep 0.5
    start_worker w3; start_worker w4
    wait_master ;;
  stop_worker)  # SIGSTOP past the liveness timeout, then SIGCONT
    extra=(--set 'scheduler { lease_floor_s: 5 }')  # as kill_one_worker
    start_worker w1; start_worker w2
    start_master "$cfg" "${extra[@]}"
    wait_generation 60
    kill -STOP "$pid_w1"
    sleep 2
    kill -CONT "$pid_w1"
    wait_master
    # The stopped worker was forgotten (2 s > worker_timeout_s 1.2) and its units went to
    # the other; back, it answered units already answered: duplicates, not double counts.
    [ "$(json_field "$WORK/fleet.json" workers_lost)" -ge 1 ] || fail "the stopped worker was not dropped: $(cat "$WORK/fleet.json")"
    [ $(( $(json_field "$WORK/fleet.json" units_reissued_worker_lost) + $(json_field "$WORK/fleet.json" units_backed_up) )) -ge 1 ] \
      || fail "its units were not re-issued: $(cat "$WORK/fleet.json")" ;;
  loss10 | loss30)  # kernel drops 10% / 30% of UDP datagrams inside the namespace
    pct=${case_name#loss}
    budget=$((budget / 2))  # 100 generations
    extra=(--set "budget { max_evaluations: $budget }")
    nft add table inet qdfault
    nft add chain inet qdfault in '{ type filter hook input priority 0; }'
    nft add rule inet qdfault in meta l4proto udp numgen random mod 100 lt "$pct" drop
    start_worker w1 "delay_ms=1"; start_worker w2 "delay_ms=1"
    start_master "$cfg" "${extra[@]}"
    wait_master
    # (No pipe into grep -q: with pipefail, grep closing early can fail the pipeline.)
    rules=$(nft list ruleset)
    [[ "$rules" == *"numgen random mod 100"* ]] || fail "loss rule vanished: $rules"
    # A lost unit or result goes again as a backup copy (or, the last resort, at its lease).
    recovered=$(( $(json_field "$WORK/fleet.json" units_reissued) + $(json_field "$WORK/fleet.json" units_backed_up) ))
    [ "$recovered" -ge 1 ] || fail "no unit was lost at $pct% loss? $(cat "$WORK/fleet.json")"
    if [ ${#fleet_set[@]} -gt 0 ] && [ "$(json_field "$WORK/fleet.json" train_units)" = 0 ]; then  # lost learner chunks were asked for again
      [ "$(json_field "$WORK/fleet.json" pg_variation_stale)" -ge 1 ] || fail "no learner chunk was lost at $pct% loss? $(cat "$WORK/fleet.json")"
      [ "$(json_field "$WORK/fleet.json" pg_chunks_republished)" -ge 1 ] || fail "no learner chunk was published again: $(cat "$WORK/fleet.json")"
    fi ;;
  duplicate_reorder)  # every process duplicates and reorders 20% of what it sends
    start_worker w1 "duplicate=0.2,reorder=0.2,delay_ms=5,seed=1"
    start_worker w2 "duplicate=0.2,reorder=0.2,delay_ms=5,seed=2"
    QDFLEET_FAULTS="duplicate=0.2,reorder=0.2,seed=3" start_master "$cfg"
    wait_master
    [ "$(json_field "$WORK/fleet.json" results_duplicate)" -ge 1 ] || fail "no duplicate seen" ;;
  kill_master)  # kill -9 the master, restart it with --resume; workers stay up
    start_worker w1; start_worker w2
    start_master "$cfg"
    wait_generation 70
    kill -9 "$master_pid"
    wait "$master_pid" 2>/dev/null || true
    gen=$("$QD_ARCHIVE" info "$WORK/fleet/checkpoint.pb" | sed -n 's/^generation: //p')
    [ "$gen" -ge 60 ] || fail "checkpoint at generation $gen, expected >= 60"
    start_master --resume "$WORK/fleet/checkpoint.pb"
    wait_master
    "$QD_ARCHIVE" info "$WORK/fleet/checkpoint.pb" | grep -q "^epoch: 1$" || fail "epoch not 1" ;;
  interrupt_master)  # SIGINT the master (most likely mid-training), then --resume
    start_worker w1; start_worker w2
    start_master "$cfg"
    wait_generation 40
    kill -INT "$master_pid"
    set +e
    wait "$master_pid"
    code=$?
    set -e
    [ "$code" = 130 ] || fail "interrupted master exit $code, want 130: $(cat "$WORK/master.err")"
    # Its checkpoint is of a whole generation: with the agents trained (a phase in progress
    # was finished on the master's threads), the run resumes to the reference's archive.
    gen=$("$QD_ARCHIVE" info "$WORK/fleet/checkpoint.pb" | sed -n 's/^generation: //p')
    [ "$gen" -ge 40 ] || fail "checkpoint at generation $gen, expected >= 40"
    start_master --resume "$WORK/fleet/checkpoint.pb"
    wait_master ;;
  rogue)  # a publisher without manners: garbage on every channel
    start_worker w1; start_worker w2
    start_master "$cfg"
    wait_generation 10
    timeout 30 "$QD_INJECT" --lcm-url "$url" --seconds 2 --rate 3000 >"$WORK/inject.out"
    wait_master
    # Each kind of hostile message was seen and refused for its own reason (the NaN and
    # oversized results name live units: the genuine results still won them).
    for reason in "malformed heartbeat" "malformed request" "malformed result" \
                  "result for an unknown unit" "result from another run or epoch" \
                  "result with wrong sizes" "result with non-finite values"; do
      grep -q "\"$reason\":[1-9]" "$WORK/fleet.json" || fail "no '$reason' reject counted: $(cat "$WORK/fleet.json")"
    done
    # The fake workers took units and never answered: the units went to others (as backup
    # copies, or when their leases ran out: 0.15 s, long before worker_timeout_s); later
    # the fakes were forgotten.
    [ $(( $(json_field "$WORK/fleet.json" units_reissued_lease_expired) + $(json_field "$WORK/fleet.json" units_backed_up) )) -ge 1 ] \
      || fail "the fake workers' units were not re-issued: $(cat "$WORK/fleet.json")"
    [ "$(json_field "$WORK/fleet.json" workers_lost)" -ge 1 ] || fail "the fake workers were not dropped: $(cat "$WORK/fleet.json")"
    # The workers survived the hostile work units, refused them, left on the master's end
    # and said so.
    for w in w1 w2; do
      pid_var=pid_$w
      wait_pids 5 "${!pid_var}"
      grep -q "evaluations" "$WORK/$w.err" || fail "worker $w did not finish cleanly: $(cat "$WORK/$w.err")"
      grep -q " [1-9][0-9]* malformed units rejected" "$WORK/$w.err" || fail "worker $w refused no hostile unit: $(tail -3 "$WORK/$w.err")"
    done ;;
  rogue_hmac)  # with a key, even well-formed forged results are dropped
    head -c 32 /dev/urandom >"$WORK/fleet.key"
    key=(--key-file "$WORK/fleet.key")
    start_worker w1; start_worker w2
    start_master "$cfg"
    wait_generation 10
    timeout 30 "$QD_INJECT" --lcm-url "$url" --seconds 2 --rate 3000 --forge >"$WORK/inject.out"
    # The same forgeries, all of them to the master's own address, where the answers come.
    timeout 30 "$QD_INJECT" --lcm-url "$url" --seconds 1 --rate 3000 --forge --to-master >"$WORK/inject2.out"
    wait_master
    # Every forgery is counted, on both buses: the shared group's alone would be a third.
    sent=$(( $(sed -n 's/.*sent \([0-9]*\) hostile.*/\1/p' "$WORK/inject.out") + $(sed -n 's/.*sent \([0-9]*\) hostile.*/\1/p' "$WORK/inject2.out") ))
    counted=$(sed -n 's/.*"missing or wrong HMAC":\([0-9]*\).*/\1/p' "$WORK/fleet.json")
    [ "${counted:-0}" -ge $(( sent * 6 / 10 )) ] || fail "$sent forgeries, ${counted:-0} counted: $(cat "$WORK/fleet.json")" ;;
  join_midrun)  # a worker started mid-run joins and takes work
    start_worker w1
    start_master "$cfg"
    wait_generation 40
    start_worker w2
    wait_master
    wait_pids 5 "$pid_w2"
    units=$(sed -n 's/.*: \([0-9]*\) units.*/\1/p' "$WORK/w2.err")
    [ "${units:-0}" -gt 0 ] || fail "the late worker took no work: $(cat "$WORK/w2.err")" ;;
  *) fail "unknown case $case_name" ;;
esac
check_result
