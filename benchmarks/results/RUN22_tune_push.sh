#!/bin/sh
# Issue 23: the joint push on the tuning problems (seed 1, never reported as the benchmark), the random family, the
# Panda (the robot whose runs it freed on seed 0): no push, 100 N m (the default), 200 N m, and 100 N m over a
# 0.5 rad band, one process per configuration (outcomes are simulated time: load-independent).  NEO and the
# default beside it on the same problems: `python -m benchmarks dynamic --seed 1` (dynamic_heldout1/).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/tune_push
for c in online-push0 online-push200 online-push100-b05; do
    nice -n 5 .venv/bin/python -m benchmarks tune --seed 1 --families random --robots panda --problems 50 \
        --configs $c --out $OUT/$c --resume > $OUT-$c.log 2>&1 &
done
wait
# already run at the same commit's code (the default): NEO and vf-safe on the same 50 problems
# .venv/bin/python -m benchmarks dynamic --families random --robots panda --methods neo,vf-safe --seed 1 \
#     --duration 20 --out benchmarks/results/dynamic_heldout1
