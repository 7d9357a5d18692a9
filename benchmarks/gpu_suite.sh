#!/usr/bin/env bash
# The GPU measurements of docs/benchmarks.md in one 10-minute call, on a GPU machine with the stack installed (see
# ../shared/device/README.md), from the repository root:  bash benchmarks/gpu_suite.sh
# Results land in $OUT (default /tmp/bench). Each step has its own time limit (together 575 s: enough with Warp's
# kernel cache staged, not for a cold compile), so one failure or a slow step leaves the rest. The limits were set
# for the compiled step, the CUDA default since the twenty-second session, before the suite ran with it.
# `[post_physics-tron1_rough]`, not a default mode, is left to a call of its own
# (`pytest tests/test_env_cuda.py -k 'tron1_rough and post_physics'`), as are the learning profile
# (`train_throughput.py --profile`) and the torch.compile A/B of learning (docs/benchmarks.md, "Ready for the next
# machine").
# The solver sweep, the 1024/8192-env throughput and the mini-batch generator were measured on 2026-12-16
# (docs/benchmarks.md) and are not repeated.
set -u
OUT=${OUT:-/tmp/bench}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
date -u +%FT%TZ | tee -a "$OUT/gpu.txt"
git rev-parse --short HEAD 2>/dev/null | tee -a "$OUT/gpu.txt"
# Compile the kernels of both tasks first (64 envs, a few steps), each with its own limit, and keep Warp's cache in
# $OUT to stage on the next machine (../shared/device/README.md): on a cold cache the compile takes minutes, most of
# it the heightfield collision of tron1_rough, and the tests below would spend their limits on it. The staged cache
# (scripts/cuda_kernel_cache.py) should leave nothing to compile: the count of new binaries says whether it did.
cubins() { find "${WARP_CACHE_PATH:-$HOME/.cache/warp}" -name '*.cubin' 2>/dev/null | wc -l; }
TASKS=${TASKS:-tron1_flat tron1_rough}
has() { [[ " $TASKS " == *" $1 "* ]]; }
for task_limit in tron1_flat:45 tron1_rough:75; do
  task=${task_limit%:*} before=$(cubins)
  has "$task" || continue
  timeout "${task_limit#*:}" python benchmarks/env_throughput.py --task "$task" --num_envs 64 --steps 5 --warmup 5 \
    > "$OUT/warmup_$task.log" 2>&1
  echo "$task: $(( $(cubins) - before )) CUDA modules compiled ($before staged); $(tail -1 "$OUT/warmup_$task.log")" \
    | tee -a "$OUT/warmup.log"
done
[[ -n "${WARP_CACHE_PATH:-}" ]] && tar czf "$OUT/warpcache.tgz" -C "$(dirname "$WARP_CACHE_PATH")" \
  "$(basename "$WARP_CACHE_PATH")"
# The CUDA tests in four groups, the rough ones last, so that one slow test leaves the others' results (twice a
# limit ended the run inside test_captured_step_matches_eager[post_physics-tron1_rough]): SIGINT lets pytest print
# its summary, and faulthandler_timeout dumps every thread's stack of a test that runs longer than 45 s.
cuda_tests() {
  timeout -s INT "$1" python -m pytest -v --tb=short -p no:cacheprovider -o faulthandler_timeout=45 "${@:2}" 2>&1 \
    | tee -a "$OUT/cuda_tests.log"
}
if has tron1_flat; then
  cuda_tests 70 tests/test_device_and_sampling.py tests/test_barlow_cuda.py
  cuda_tests 140 tests/test_env_cuda.py -k "not tron1_rough"  # four torch.compiles (~20 s each, the CUDA default)
fi
if has tron1_rough; then
  cuda_tests 110 tests/test_env_cuda.py -k "tron1_rough and whole_step"  # the training default, compiled and not
fi
cd benchmarks
has tron1_flat && timeout 60 python step_profile.py --task tron1_flat --num_envs 4096 --sections split profile 2>&1 \
  | tee "$OUT/step_flat.log"
has tron1_rough && timeout 75 python step_profile.py --task tron1_rough --num_envs 4096 --sections split profile \
  2>&1 | tee "$OUT/step_rough.log"
