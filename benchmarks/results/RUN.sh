#!/usr/bin/env bash
# The commands that made the files in this folder (run from the repository root, one after the other:
# never two timing benchmarks at once on the 2-core machine).
set -u
.venv/bin/vfplan bench mbm --robot panda --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_panda --quiet > benchmarks/results/mbm10_panda.log 2>&1
.venv/bin/vfplan bench mbm --robot ur5 --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_ur5 --quiet > benchmarks/results/mbm10_ur5.log 2>&1
.venv/bin/python benchmarks/iteration_cost.py --quick --json benchmarks/results/iteration_cost.json \
    > benchmarks/results/iteration_cost.txt 2>&1
.venv/bin/python -m benchmarks collision > benchmarks/results/collision.txt 2>&1
.venv/bin/python benchmarks/ompl_vs_hybrid.py --seeds 5 > benchmarks/results/ompl_vs_hybrid.txt 2>&1
.venv/bin/python -m benchmarks soak --per-robot 300 --json benchmarks/results/soak300.json \
    > benchmarks/results/soak300.log 2>&1
