#!/bin/sh
# Issue 23: the cycle times after the online cycle's Python was trimmed (the scene moved by translation alone for
# obstacles that never turn, the field's boxes refreshed through views, the stepper's command compiled, the layer's
# build without per-member arrays), measured alone on the machine (under the bench lock), at the commit in
# benchmarks/results/dynamic_v9/commit_timing.txt.  Run from the repository root with the [neo] extra installed.
# The same command as RUN18_timing.sh step 2 (4 ready-crossing problems per robot, 10 s each, NEO beside).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v9
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --problems 4 --methods vf-safe,neo,vf-paper --duration 10 --out $OUT/timing > $OUT/timing_log.txt 2>&1
