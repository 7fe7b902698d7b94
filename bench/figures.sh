#!/usr/bin/env bash
# Remakes the figures in docs/figures/ from the simple corridor (whole run, 8 chirp loops, both radars,
# the simulator's clean preset, sigma_a estimated with the peak rule, as docs/results.md's tables;
# the overview at 50, inside every clean plateau):
#   bash bench/figures.sh [WORK_DIR]      (default out/figures; about 15 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/figures}
run=$out/corridor
rpm=.venv/bin/rpm-ros
[ -f "$run/simulated.json" ] || $rpm simulate rpm_ros/data/scenes/simple/corridor.yaml --out "$run" --loops 8 --no-bag --quiet \
  --effect preset=clean
$rpm map "$run" --out "$out/map" --sigma-a 50 --quiet
$rpm compare "$run" --out "$out/compare" --set occupancy.sigma_a_rule=peak --quiet
$rpm tune "$run" --values 20,30,40,50,60,70,80,100,120,150,200,300 --gt "$run/gt/map.yaml" --out "$out/tune" \
  --set occupancy.sigma_a_rule=peak --quiet
.venv/bin/python bench/antenna_ablation.py --run "$run" --out "$out/ablation" --set occupancy.sigma_a_rule=peak
mkdir -p docs/figures
cp "$out/map/overview.png" docs/figures/overview.png
cp "$out/compare/corridor/compare.png" docs/figures/compare_corridor.png
cp "$out/tune/tune.png" docs/figures/tune_corridor.png
cp "$out/ablation/ablation.png" docs/figures/ablation.png
echo "docs/figures: overview.png compare_corridor.png tune_corridor.png ablation.png"
