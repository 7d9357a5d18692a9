#!/usr/bin/env bash
# The measurements of docs/benchmarks.md in one go, on a GPU machine with the stack installed (see
# ../shared/device/README.md), from the repository root:  bash benchmarks/gpu_suite.sh
# Results land in $OUT (default /tmp/bench). Each step has its own time limit, so one failure leaves the rest.
set -u
OUT=${OUT:-/tmp/bench}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt"
date -u +%FT%TZ | tee -a "$OUT/gpu.txt"
timeout 240 python benchmarks/env_throughput.py --task tron1_flat --num_envs 1024 4096 8192 --steps 300 \
  --device cuda:0 2>&1 | tee "$OUT/env_flat.log"
timeout 200 python benchmarks/train_throughput.py --task tron1_flat --algo barlow --num_envs 4096 \
  --iterations 10 --warmup 2 --device cuda:0 --profile 2>&1 | tee "$OUT/train_flat.log"
timeout 200 python benchmarks/rough_gpu_check.py 2>&1 | tee "$OUT/rough.log"
timeout 200 python -m pytest -q tests/test_env_cuda.py tests/test_barlow_cuda.py 2>&1 | tee "$OUT/cuda_tests.log"
