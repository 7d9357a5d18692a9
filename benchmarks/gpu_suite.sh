#!/usr/bin/env bash
# The GPU measurements of docs/benchmarks.md in one 10-minute call, on a GPU machine with the stack installed (see
# ../shared/device/README.md), from the repository root:  bash benchmarks/gpu_suite.sh
# Results land in $OUT (default /tmp/bench). Each step has its own time limit (together under 570 s, the first
# kernel compile included), so one failure or a slow step leaves the rest.
set -u
OUT=${OUT:-/tmp/bench}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
date -u +%FT%TZ | tee -a "$OUT/gpu.txt"
git rev-parse --short HEAD 2>/dev/null | tee -a "$OUT/gpu.txt"
timeout 170 python -m pytest -q tests/test_env_cuda.py tests/test_barlow_cuda.py tests/test_device_and_sampling.py \
  2>&1 | tee "$OUT/cuda_tests.log"
cd benchmarks
timeout 100 python step_profile.py --task tron1_flat --num_envs 4096 2>&1 | tee "$OUT/step_flat.log"
timeout 150 python step_profile.py --task tron1_rough --num_envs 4096 --sections split profile 2>&1 \
  | tee "$OUT/step_rough.log"
timeout 50 python env_throughput.py --task tron1_flat --num_envs 1024 8192 --steps 200 --device cuda:0 2>&1 \
  | tee "$OUT/env_flat.log"
timeout 80 python train_throughput.py --task tron1_flat --algo barlow --num_envs 4096 --iterations 5 --warmup 2 \
  --device cuda:0 2>&1 | tee "$OUT/train_flat.log"
timeout 20 python minibatch_generator.py --num_envs 4096 --device cuda:0 2>&1 | tee "$OUT/minibatch.log"
