#!/usr/bin/env bash
# The final runs (after the band's last changes), one after the other, from the repository root.
set -u
rm -rf benchmarks/results/mbm10_panda benchmarks/results/mbm10_ur5
.venv/bin/vfplan bench mbm --robot panda --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_panda --quiet > benchmarks/results/mbm10_panda.log 2>&1
.venv/bin/vfplan bench mbm --robot ur5 --limit 10 --methods ompl,plain,hybrid --workers 1 \
    --out benchmarks/results/mbm10_ur5 --quiet > benchmarks/results/mbm10_ur5.log 2>&1
.venv/bin/python benchmarks/ompl_vs_hybrid.py --seeds 5 > benchmarks/results/ompl_vs_hybrid.txt 2>&1
