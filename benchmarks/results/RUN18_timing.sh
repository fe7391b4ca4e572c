#!/bin/sh
# Issue 23: the timings, measured alone on the machine (under the bench lock, after the outcome runs of
# RUN18.sh), at the commit in benchmarks/results/dynamic_v8/commit_timing.txt (step 1, the shipped scenes, re-run alone at the next commit, after the sphere filter was warmed up before t = 0: one Denso cycle had loaded it from the cache mid-run and overrun the period).  Run from the repository root with
# the [neo] extra installed.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v8
# 1. vfplan run with no flags on every shipped moving scene (the two-arm scene included): outcome and cycle cost.
for s in dynamic_denso_box dynamic_panda_walker dynamic_ur5_swing dynamic_two_ur5; do
    echo "== vfplan run scenarios/$s.yaml"
    flock /tmp/vfplan-bench.lock .venv/bin/vfplan run scenarios/$s.yaml --out /tmp/vfplan-run18-$s
done > $OUT/run_scenes.txt 2>&1
# 2. Cycle times against NEO in one run: the first 4 ready-crossing problems per robot, 10 s each.
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --problems 4 --methods vf-safe,neo,vf-paper --duration 10 --out $OUT/timing > $OUT/timing_log.txt 2>&1
