#!/usr/bin/env bash
# MotionBenchMaker again after self-pair distances went back to "hulls while apart, meshes
# once touching", with margin checks on the same rule (from the root). Hybrid plans with
# margins, so both robots are re-run.
set -u
rm -rf benchmarks/results/mbm10_ur5
.venv/bin/vfplan bench mbm --robot ur5 --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_ur5 --quiet > benchmarks/results/mbm10_ur5.log 2>&1
rm -rf benchmarks/results/mbm10_panda
.venv/bin/vfplan bench mbm --robot panda --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_panda --quiet > benchmarks/results/mbm10_panda.log 2>&1
