#!/usr/bin/env bash
# A qdfleet run on a Slurm allocation: qd-master on the first node (where this batch script
# runs), one qd-worker per node on all nodes (srun), over LCM udpm with multicast TTL 1, a
# port of its own per job and a fresh HMAC key per job.
#
#   sbatch --nodes=4 --cpus-per-task=32 deploy/slurm/qdfleet.sbatch deploy/configs/arm_cvt.pbtxt [qd-master options]
#
# Environment: QD_BUILD_DIR (default $SLURM_SUBMIT_DIR/build, on a shared file system),
# QD_OUT (default out/slurm-<job id>), QD_GROUP (239.255.76.67), QD_PORT (default 7667 +
# job id mod 1000, so concurrent jobs do not hear each other).
# The nodes must share a multicast-capable network (see deploy/multihost/README.md).
#SBATCH --job-name=qdfleet
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=8
#SBATCH --time=01:00:00
#SBATCH --output=qdfleet-%j.out
set -euo pipefail

if [ $# -lt 1 ] || [ "$1" = --help ] || [ "$1" = -h ]; then
  echo "usage: sbatch [sbatch options] deploy/slurm/qdfleet.sbatch CONFIG [qd-master options...]"
  [ $# -ge 1 ] && exit 0 || exit 2
fi
config=$1
shift
: "${SLURM_JOB_ID:?run this script with sbatch}"
submit=${SLURM_SUBMIT_DIR:-$PWD}
bin=${QD_BUILD_DIR:-$submit/build}
out=${QD_OUT:-$submit/out/slurm-$SLURM_JOB_ID}
group=${QD_GROUP:-239.255.76.67}
port=${QD_PORT:-$((7667 + SLURM_JOB_ID % 1000))}
url="udpm://$group:$port?ttl=1&recv_buf_size=4194304"
threads=${SLURM_CPUS_PER_TASK:-1}

# One key per job, readable only by the job's user, on the shared file system.
key="$submit/.qdfleet-$SLURM_JOB_ID.key"
(umask 077 && head -c 32 /dev/urandom >"$key")
trap 'rm -f "$key"' EXIT

master_node=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)
echo "qdfleet: job $SLURM_JOB_ID, master on $master_node, $SLURM_JOB_NUM_NODES worker node(s) x $threads thread(s), $url"

# Workers: one task per node, all nodes; --overlap lets the first node's worker share the
# batch step's CPUs with the master (the master itself needs little CPU).
srun --overlap --nodes="$SLURM_JOB_NUM_NODES" --ntasks-per-node=1 --cpus-per-task="$threads" \
  "$bin/qd-worker" --lcm-url "$url" --threads "$threads" --key-file "$key" --exit-on-done --quiet &
workers=$!

set +e
"$bin/qd-master" "$config" "$@" --lcm-url "$url" --key-file "$key" --out "$out" --continue
rc=$?
set -e
# Workers leave on the master's final STATUS; do not let a stuck one hold the allocation.
for _ in $(seq 1 30); do kill -0 "$workers" 2>/dev/null || break; sleep 1; done
kill "$workers" 2>/dev/null || true
wait "$workers" 2>/dev/null || true
echo "qdfleet: master exit code $rc, output in $out"
exit "$rc"
