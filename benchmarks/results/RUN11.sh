#!/bin/sh
# Issue 23, item 6: the ready-crossing family (40 per robot) and the random family (the 50 + 50 of RUN9, the same
# seeds) after the NEO peer's fixes (elastic fallback keeping the obstacle's velocity term; the shoulder's bodies not
# paired with the mounting bench).  250 Hz, 20 s per run, under the bench lock, resumable.
# Run from the repository root, with the [neo] extra installed (pip install -e '.[neo]').
# One BLAS thread: NEO's and the field's small matrices gain nothing from threads, and on the shared 2-core
# machine threaded BLAS put 10+ ms spikes into NEO's cycle p99.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
# First pass (the shared machine was loaded: 20-50 s per run): the first 15 problems of each robot, so that both
# robots have a baseline; the commands below resume from it (the first 15 of 40 are the same problems, seeded by
# index).  The committed runs.jsonl holds this pass.
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --problems 15 --methods neo,vf-extrapolate,vf --duration 20 --out benchmarks/results/dynamic_v2 --resume \
    >> benchmarks/results/dynamic_v2/log_ready.txt 2>&1
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --methods neo,vf-extrapolate,vf --duration 20 --out benchmarks/results/dynamic_v2 --resume \
    >> benchmarks/results/dynamic_v2/log_ready.txt 2>&1
# The random family: NEO again (its changes alter it; RUN9's vf-* rows stand).
flock /tmp/vfplan-bench.lock .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda \
    --methods neo --duration 20 --out benchmarks/results/dynamic_v2 --resume \
    > benchmarks/results/dynamic_v2/log_random.txt 2>&1
