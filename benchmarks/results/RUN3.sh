#!/usr/bin/env bash
# MotionBenchMaker again after self-collision distances were made exact near the meshes (from the root).
set -u
rm -rf benchmarks/results/mbm10_panda benchmarks/results/mbm10_ur5
.venv/bin/vfplan bench mbm --robot panda --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_panda --quiet > benchmarks/results/mbm10_panda.log 2>&1
.venv/bin/vfplan bench mbm --robot ur5 --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_ur5 --quiet > benchmarks/results/mbm10_ur5.log 2>&1
