#!/usr/bin/env bash
# MotionBenchMaker again after the last collision-layer change (from the repository root): a reported
# clearance is the exact minimum with self pairs on their meshes, found by measuring meshes only while
# their hulls are nearer than the least exact distance so far; a margin check asks the meshes of every
# self pair within the margin. Hybrid plans with margins, so both robots are re-run. (RUN3.sh's runs
# measured every self pair within 3 cm on its meshes, which made the UR5's reporting pass slow.)
set -u
rm -rf benchmarks/results/mbm10_ur5 benchmarks/results/mbm10_panda benchmarks/results/.mbm10_*.partial.jsonl
.venv/bin/vfplan bench mbm --robot ur5 --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_ur5 --quiet > benchmarks/results/mbm10_ur5.log 2>&1
.venv/bin/vfplan bench mbm --robot panda --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_panda --quiet > benchmarks/results/mbm10_panda.log 2>&1
