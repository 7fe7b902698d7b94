#!/usr/bin/env bash
# Exact and grouped back-projection on a GPU, against the CPU (docs/performance.md, On a GPU).
#   bash bench/gpu.sh prepare    here: a short two-radar run (corridor, 1.5 s, 4 loops) into .gpu/run
#   bash bench/gpu.sh run        on the GPU machine (numpy, scipy, PyYAML, tqdm, matplotlib and CUDA
#                                torch there; .gpu carried): the kernel's cell-updates/s against eager
#                                torch, then bench/gpu_check.py; about 3 minutes on one H100
#   bash bench/gpu.sh dry-run    here: the same on the CPU at a tiny size (what the tests run)
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-python3}
[ -x .venv/bin/python ] && [ -z "${PYTHON:-}" ] && py=.venv/bin/python
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH} PYTHONUNBUFFERED=1
case "${1:-}" in
  prepare)
    rm -rf .gpu/run
    grep -qx '/.gpu/' .git/info/exclude 2>/dev/null || echo '/.gpu/' >> .git/info/exclude
    $py -m rpm_ros.cli simulate rpm_ros/data/scenes/simple/corridor.yaml --out .gpu/run --duration 1.5 \
      --loops 4 --no-bag --quiet
    du -sh .gpu ;;
  run)
    nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
    $py bench/backprojection.py --device cuda --loops 64 --repeat 3 --kernels eager,exact,grouped
    $py bench/gpu_check.py --run .gpu/run --device cuda --loops 64 --frames 12 ;;
  dry-run)
    out=${2:-$(mktemp -d)}
    [ -f "$out/run/params.yaml" ] || $py -m rpm_ros.cli simulate rpm_ros/data/scenes/simple/corridor.yaml \
      --out "$out/run" --duration 0.4 --loops 2 --no-bag --quiet
    $py bench/backprojection.py --device cpu --loops 2 --repeat 1 --kernels eager,exact,grouped
    $py bench/gpu_check.py --run "$out/run" --device cpu --loops 2 --frames 2 ;;
  *)
    echo "usage: bash bench/gpu.sh prepare | run | dry-run [WORK_DIR]" >&2; exit 2 ;;
esac
