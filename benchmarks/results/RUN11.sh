#!/bin/sh
# Issue 23, item 6: the ready-crossing family (40 per robot) and the random family (the 50 + 50 of RUN9, the same
# seeds) after the NEO peer's fixes (an elastic fallback that keeps each damper's obstacle-velocity term; the
# shoulder's bodies not paired with the mounting bench).  250 Hz, 20 s per run, under the bench lock, resumable.
# Run from the repository root, with the [neo] extra installed (pip install -e '.[neo]').
# One BLAS thread: NEO's and the field's small matrices gain nothing from threads, and on the shared 2-core
# machine threaded BLAS put 10+ ms spikes into NEO's cycle p99.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v2
# 1. (run) The first 15 ready-crossing problems of each robot, every method of the baseline (the shared machine
#    was loaded: 15-50 s per run).  The first 15 of 40 are the same problems (seeded by index).  After this pass
#    the generator learnt the base-path rule (the box keeps 5 cm from the base column, which no controller can
#    move): of the 80 problems only Panda 1, 15, 17, 19 and 31 changed; Panda 1's three runs were dropped from
#    runs.jsonl and this command run again (it ran only those).
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --problems 15 --methods neo,vf-extrapolate,vf --duration 20 --out $OUT --resume >> $OUT/log_ready.txt 2>&1
# 2. (run) The random family, NEO only: its changes alter it (RUN9's vf-* rows stand; same problems, same seeds).
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda \
    --methods neo --duration 20 --out $OUT --resume >> $OUT/log_random.txt 2>&1
# 3. (to run: resumes from 1) The rest of the ready-crossing family, problems 15-39.
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --methods neo,vf-extrapolate,vf --duration 20 --out $OUT --resume >> $OUT/log_ready.txt 2>&1
