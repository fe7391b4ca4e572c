#!/bin/sh
# Issue 23, the closing run: every method on the complete sets (ready-crossing 40 and random 50 per robot),
# both robots, 250 Hz, 20 s per run, the sound space-time judge with self-collision; vfplan run's defaults
# (vf-safe: the online profile at the commit in dynamic_v6/commit.txt), NEO and the paper profile (vf-paper, on
# the crossings) in the same run.  Run from the repository root with the [neo] extra installed.  The two families
# ran at once (one process each) on the 2-core machine: the outcomes are simulated time and do not depend on the
# load; the cycle-time columns do and are not the cycle-time result (RUN16_timing.sh measures those alone).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v6
nice -n 5 .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --methods vf-safe,neo,vf-paper --duration 20 --out $OUT/ready --resume >> $OUT/log_ready.txt 2>&1 &
nice -n 5 .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda \
    --methods vf-safe,neo --duration 20 --out $OUT/random --resume >> $OUT/log_random.txt 2>&1 &
wait
