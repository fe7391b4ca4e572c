#!/bin/sh
# Issue 23, phase 1: the safety layer (vf with and without it) and NEO, in one run: the first 20 problems of the
# dynamic benchmark and 6 hand-made crossings from the ready pose per robot, 250 Hz, 20 s each.
# Run from the repository root, with the [neo] extra installed (pip install -e '.[neo]').
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p benchmarks/results/safety
# 1. Outcomes (success, collisions, clearance: simulated time, independent of the machine's load). Run niced and
#    without the bench lock while another helper's timing benchmark held it for hours; its cycle times are NOT
#    reported (the machine was loaded).
nice -n 19 .venv/bin/python -m benchmarks safety --robots ur5,panda --problems 20 --crossings 6 \
    --methods vf-extrapolate,vf+safety,vf+safety+approach,neo \
    --duration 20 --out benchmarks/results/safety --resume > benchmarks/results/safety/log.txt 2>&1
# 2. Cycle cost, under the bench lock: a few problems per robot, the layer against vf and NEO in the same run.
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks safety --robots ur5,panda --problems 4 --crossings 0 \
    --methods vf-extrapolate,vf+safety,vf+safety+approach,neo --duration 10 --out benchmarks/results/safety_timing \
    > benchmarks/results/safety_timing.log 2>&1
# 3. The QP solvers on recorded cycles of the same layer (under the lock):
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks qp --problems 4 --duration 10 \
    > benchmarks/results/safety_qp_solvers.txt 2>&1
