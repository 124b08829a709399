#!/usr/bin/env bash
# Does the suite catch the bugs its test names promise to catch? Applies deliberate bugs
# ("mutations") one at a time to a scratch copy of this tree, rebuilds it and runs the tests
# that should go red, and reports each mutation as caught (a test failed) or missed.
# Not part of the test suite: about 25 minutes on 2 cores (one full build, then one small
# rebuild per mutation).
#   bash deploy/mutation-check.sh [SCRATCH_DIR]
#   QD_MUTATIONS=REGEX bash deploy/mutation-check.sh   # only the mutations whose name matches
# Exit code 1 when a mutation was missed.
set -euo pipefail
cd "$(dirname "$0")/.."
src=$PWD
scratch=${1:-$(mktemp -d /tmp/qdfleet-mutants-XXXXXX)}
mkdir -p "$scratch/tree"
# The working tree as it is (tracked files and untracked ones git does not ignore).
git ls-files -z --cached --others --exclude-standard | xargs -0 cp --parents -t "$scratch/tree"
cd "$scratch/tree"
echo "== building a scratch copy in $scratch"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DQDFLEET_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build -j "$(nproc)" >"$scratch/build.log" 2>&1 || { tail -20 "$scratch/build.log"; exit 2; }

# name @ file @ sed expression (must change the file) @ ctest regex of the tests that must fail
mutations=(
  "archive keeps an equal or worse candidate@master/archive/archive.cc@s/!(batch.fitness\[i\] > fitness_\[cell\])/!(batch.fitness[i] >= fitness_[cell] - 1.0)/@ArchiveTest"
  "no Adam bias correction@master/emitters/es_optimizer.cc@s/std::sqrt(1 - std::pow(p_.adam_beta2, t)) \//1.0f \//@EsOptimizer"
  "ES gradient without 1/sigma@master/emitters/es_optimizer.cc@s/g \/= static_cast<float>(p_.population) \* p_.sigma;/g \/= static_cast<float>(p_.population);/@EsOptimizer.TwoSteps"
  "ES mirror term doubled@master/emitters/es_optimizer.cc@s/(r\[2 \* pair\] - r\[2 \* pair + 1\])/(r[2 * pair] - 2 * r[2 * pair + 1])/@EsOptimizer.TwoSteps"
  "a dead worker's units are not re-issued@master/run/scheduler.cc@s/lost) requeued += requeue_front(id, acknowledged);/lost) { (void)id; (void)acknowledged; }/@Scheduler"
  "NaN results for live units accepted@master/run/master.cc@s/if (!valid_values_finite(r)) return/if (false) return/@faults_rogue"
  "ES samples without their noise@common/es_noise.cc@s/out\[j\] = base\[j\] + scale \* eps\[j\];/out[j] = base[j];/@EsOptimizer|EsFamily"
  "workers rebuild samples with the wrong sign@common/wire/work_unit.cc@s/perturb(base(unit.base_index\[i\]), g, key, unit.noise_scale\[i\], x);/perturb(base(unit.base_index[i]), g, key, -unit.noise_scale[i], x);/@EsOverTheWire"
  "NS-ES picks its members uniformly@master/emitters/es_family.cc@s/  double u = rng.uniform() \* total;/  return static_cast<int>(rng.index(static_cast<uint64_t>(m)));\n  double u = 0;/@EsFamily"
  "isoline without its line term@common/es_noise.cc@s/const float step = line_sigma \* line;/const float step = 0.0f * line;/@EsOverTheWire|IsolineTest|MapElites"
  "SplitMix64 constant changed@common/rng.h@s/0xBF58476D1CE4E5B9ULL/0xBF58476D1CE4E5BBULL/@RngTest.StreamIsSplitMix64"
  "HMAC without the channel@common/wire/message_auth.cc@s/      EVP_MAC_update(ctx, reinterpret_cast<const unsigned char\*>(channel.data()), channel.size()) != 1 ||//@MessageAuth"
  "Gaussian mutation with twice its sigma@master/emitters/mutation.cc@s/Eigen::MatrixXf children = parents + sigma \* noise;/Eigen::MatrixXf children = parents + 2 * sigma * noise;/@golden_map_elites"
  "checkpoint checksum not checked@master/run/checkpoint.cc@s/  if (!whole)/  if (false)/@CheckpointFile"
  "TD3 bootstraps past termination@common/learning/td3.cc@s/(1.0f - b.dones.array()) \\* static_cast<float>(settings_.discount)/static_cast<float>(settings_.discount)/@Td3.TerminationEnds"
  "policy gradient ascends the wrong way@common/learning/td3_losses.h@s/Matrix::Constant(1, obs.cols(), -T(1) \\/ n)/Matrix::Constant(1, obs.cols(), T(1) \\/ n)/@Td3Losses.PolicyLoss|Td3.Solves|Td3.PolicyImprovement"
  "ReLU passes negative inputs@common/learning/mlp.h@s/(tape.pre\\[l\\].array() > T(0)).select(delta, T(0))/delta/@Mlp.Backward"
  "a worker's replica lets a late chunk overwrite newer observations@worker/learner_replica.cc@s/if (held_\[static_cast<size_t>(slot)\] > index) continue;/(void)0;/@LearnerReplica"
  "SAC's temperature ascends its loss@common/learning/sac_losses.h@s/if (grad != nullptr) \*grad = loss;/if (grad != nullptr) *grad = -loss;/@Sac.TheTemperatureFalls"
  "SAC's critic target without the entropy term@common/learning/sac_losses.h@s/next_q1.cwiseMin(next_q2) - alpha \* next_log_prob/next_q1.cwiseMin(next_q2)/@SacLosses.TheCriticTargets"
  "PBT's best agents copy the worst@master/emitters/pbt_selection.cc@s/plan.copies.emplace_back(rank\[r\], rank\[n - counts.best + static_cast<int>(rng.index(counts.best))\]);/plan.copies.emplace_back(rank[n - counts.best + static_cast<int>(rng.index(counts.best))], rank[r]);/@PbtSelection"
  "trajectory chunks accepted with NaN values@master/run/trajectory_assembly.cc@s/if (!std::isfinite(v)) return \"trajectory with non-finite values\";/(void)v;/@TrajectoryAssembly|HostileInput.Trajectories"
)

missed=0
printf "\n%-45s %s\n" "mutation" "result"
for m in "${mutations[@]}"; do
  IFS='@' read -r name file expr tests <<<"$m"
  [[ "$name" =~ ${QD_MUTATIONS:-.} ]] || continue
  cp "$file" "$scratch/original"
  sed -i "$expr" "$file"
  if cmp -s "$file" "$scratch/original"; then
    printf "%-45s %s\n" "$name" "NOT APPLIED (the code changed: update this script)"
    missed=$((missed + 1))
    continue
  fi
  if ! cmake --build build -j "$(nproc)" >"$scratch/mutant.log" 2>&1; then
    result="caught (does not compile)"
  elif ctest --test-dir build -R "$tests" -j "$(nproc)" >"$scratch/mutant.log" 2>&1; then
    result="MISSED: $tests passed"
    missed=$((missed + 1))
  else
    result="caught: $(grep -cE '\*\*\*(Failed|Timeout|Exception)' "$scratch/mutant.log" || true) failing (of tests $tests)"
  fi
  printf "%-45s %s\n" "$name" "$result"
  cp "$scratch/original" "$file"
done
cmake --build build -j "$(nproc)" >/dev/null 2>&1 || true
echo
[ "$missed" = 0 ] && echo "every mutation was caught" || echo "$missed mutation(s) missed"
[ "$missed" = 0 ]
