#!/usr/bin/env bash
# The CUDA back-end where a GPU exists (not part of the test suite, which passes without one):
#   bash deploy/gpu-check.sh
# 1. builds with QDFLEET_CUDA=ON in build-cuda (fails without a CUDA toolkit);
# 2. runs the tests labelled gpu: the device's results against the CPU evaluators, within
#    the tolerances cuda_evaluator.h documents (each skips, saying why, without a device);
# 3. qd-run on the CPU and on the device, side by side, for the arm's two configs and two
#    benchmark functions: eval/s, coverage and the archive digests (the sphere's agree).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${QD_BUILD_DIR:-build-cuda}
jobs=$(nproc)
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
cmake -S . -B "$bin" -DCMAKE_BUILD_TYPE=Release -DQDFLEET_CUDA=ON -DQDFLEET_PYTHON=OFF
cmake --build "$bin" -j "$jobs" --target qd-run qd-archive cuda_evaluator_test cuda_kernel_math_test
"$bin/cuda_kernel_math_test"
out=$(mktemp -d /tmp/qdfleet-gpu-XXXXXX)
trap 'rm -rf "$out"' EXIT
"$bin/cuda_evaluator_test" | tee "$out/gpu-tests.log"
if grep -q "SKIPPED" "$out/gpu-tests.log"; then
  echo "no usable CUDA device: the tests above skipped, and the throughput comparison is not run"
  exit 0
fi
field() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p"; }
for config in arm.pbtxt arm_cvt.pbtxt cma/sphere_map_elites.pbtxt cma/rastrigin_map_elites.pbtxt; do
  for device in cpu cuda; do
    line=$("$bin/qd-run" "deploy/configs/$config" --device "$device" --out "$out/$device" --overwrite --quiet --no-plot)
    digest=$("$bin/qd-archive" info "$out/$device/checkpoint.pb" | sed -n 's/^digest: //p')
    printf "%-32s %-5s %10.0f eval/s  coverage %6.2f%%  digest %s\n" "$config" "$device" \
      "$(echo "$line" | field eval_per_s)" "$(echo "$line" | field coverage)" "$digest"
  done
done
