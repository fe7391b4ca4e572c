#!/bin/sh
# Issue 24: the complete MotionBenchMaker sets again (7 families x 100 problems, Panda and UR5), for the methods the
# targets name (hybrid, ompl, and plain for the paired ratio), with the sphere filter and the batched checks of
# issue 24 (commit in mbm_full2.commit), the local executor on both cores as RUN6.sh did (RUN6: every method, before
# the filter).  Nothing else ran on the machine meanwhile.  Re-running continues an interrupted run (--resume).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
R=benchmarks/results
git log --oneline -1 > $R/mbm_full2.commit
for robot in panda ur5; do
    flock /tmp/vfplan-bench.lock .venv/bin/vfplan bench mbm --robot $robot --methods hybrid,ompl,plain --workers 2 \
        --executor local --out $R/mbm_full2_$robot --resume --quiet >> $R/mbm_full2_$robot.log 2>&1
done
