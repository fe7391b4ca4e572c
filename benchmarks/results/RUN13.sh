#!/bin/sh
# Issue 23: vfplan run's defaults (vf-safe: the online profile, with the safety layer) against NEO, both families,
# both robots, 250 Hz, 20 s per run, the sound space-time judge with self-collision; success = reached, held at the
# end, nothing touched.  vf-paper (--profile paper: the old defaults) on the ready-crossing family beside them.
# Run from the repository root with the [neo] extra installed.  The two families ran at once (one process each,
# niced) on the shared 2-core machine while other work went on: the outcomes are simulated time and do not depend
# on the load, but the cycle-time columns of this run are load-polluted and are not the cycle-time result (see
# RUN13_timing.sh for that).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v3
# The session's time allowed the first 30 problems per robot and family (of 40 and 50): --problems 30.  The
# problems are seeded by index, so --problems 40 / 50 with --resume completes the sets.
N=${N:-30}
nice -n 5 .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda --problems $N \
    --methods vf-safe,neo,vf-paper --duration 20 --out $OUT/ready --resume >> $OUT/log_ready.txt 2>&1 &
nice -n 5 .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda --problems $N \
    --methods vf-safe,neo --duration 20 --out $OUT/random --resume >> $OUT/log_random.txt 2>&1 &
wait
