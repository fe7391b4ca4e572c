#!/bin/sh
# Issue 24: the complete MotionBenchMaker sets after the VF layer's boolean queries went through the sphere filter
# (the band's near-queries and move checks batched, certification scanned in order up to the first failure, the
# VF loop's step test proven by the spheres): hybrid, ompl and plain as RUN24_mbm.sh (commit in mbm_full3.commit),
# both cores, nothing else on the machine.  Re-running continues an interrupted run (--resume).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
R=benchmarks/results
git log --oneline -1 > $R/mbm_full3.commit
for robot in panda ur5; do
    flock /tmp/vfplan-bench.lock .venv/bin/vfplan bench mbm --robot $robot --methods hybrid,ompl,plain --workers 2 \
        --executor local --out $R/mbm_full3_$robot --resume --quiet >> $R/mbm_full3_$robot.log 2>&1
done
