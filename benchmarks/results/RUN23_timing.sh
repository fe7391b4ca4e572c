#!/bin/sh
# Issue 23: after RUN23.sh, alone on the machine (under the bench lock), at the commit in
# benchmarks/results/dynamic_v12/commit_timing.txt.  Run from the repository root with the [neo] extra installed.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v12
# 1. vfplan run with no flags on every shipped moving scene (the two-arm scene included): outcome and cycle cost.
for s in dynamic_denso_box dynamic_panda_walker dynamic_ur5_swing dynamic_two_ur5; do
    echo "== vfplan run scenarios/$s.yaml"
    flock /tmp/vfplan-bench.lock .venv/bin/vfplan run scenarios/$s.yaml --out /tmp/vfplan-run23-$s
done > $OUT/run_scenes.txt 2>&1
# 2. Cycle times against NEO in one run: the first 4 ready-crossing problems per robot, 10 s each.
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --problems 4 --methods vf-safe,neo,vf-paper --duration 10 --out $OUT/timing > $OUT/timing_log.txt 2>&1
# 3. Step 2 again, a second quiet sample of the same commit (p99s move between quiet runs): timing_2/.
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --problems 4 --methods vf-safe,neo,vf-paper --duration 10 --out $OUT/timing_2 > $OUT/timing_2_log.txt 2>&1
