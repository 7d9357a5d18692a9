#!/usr/bin/env bash
# The learning A/B of train.algorithm.update_mode on one GPU (docs/benchmarks.md, "Changes of the ninth session"),
# from the repository root:  bash benchmarks/update_mode_ab.sh   (TASK=tron1_rough for the rough task; MODES to pick
# the modes, default "trajectories graph rollout")
# First the CUDA test of the graphed update against the eager one, then the end-to-end throughput of barlow at 4096
# envs with rsl-rl's update, the graphed one and the eager rollout form, each with its own limit (about 4 minutes).
set -u
OUT=${OUT:-/tmp/bench}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
cubins() { find "${WARP_CACHE_PATH:-$HOME/.cache/warp}" -name '*.cubin' 2>/dev/null | wc -l; }
staged=$(cubins)
timeout -s INT 150 python -m pytest -v --tb=short -p no:cacheprovider tests/test_barlow_cuda.py -k graphed 2>&1 \
  | tail -40 | tee "$OUT/update_mode_test.log"
cd benchmarks
for mode in ${MODES:-trajectories graph rollout}; do
  timeout 120 python train_throughput.py --task "${TASK:-tron1_flat}" --algo barlow --num_envs 4096 --iterations 10 \
    --warmup 3 --env_steps 50 --device cuda:0 --set train.algorithm.update_mode=$mode 2>&1 | grep -E '^\{|Error' \
    | sed "s/^/$mode /" | tee -a "$OUT/update_mode_ab.log"
done
echo "Warp: $(( $(cubins) - staged )) CUDA modules compiled here, $staged staged (scripts/cuda_kernel_cache.py)" \
  | tee -a "$OUT/update_mode_ab.log"
