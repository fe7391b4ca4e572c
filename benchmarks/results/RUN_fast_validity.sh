#!/bin/sh
# Issue 24, first half: the sphere filter (vfplan_pin/model/spheres.py, sphere_kernels.py, fast_validity.py).
# 1. The sphere filter against Coal on >= 100,000 states per robot (not a timing run).
.venv/bin/python benchmarks/fast_validity_equivalence.py --out benchmarks/results/fast_validity_equivalence.txt
# 2. Validity cost per state on the motion checks OMPL makes (timing: under the machine-wide lock).
flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/collision.py --edges --problems 1 --repeats 3 \
    --out benchmarks/results/collision_edges.txt
# 3. ompl (now with the sphere filter) against plain and hybrid, paired, 2 problems per family (timing).
for robot in panda ur5; do
    flock /tmp/vfplan-bench.lock .venv/bin/vfplan bench mbm --robot "$robot" --methods ompl,plain,hybrid --limit 2 \
        --out "benchmarks/results/mbm_spheres_$robot" --quiet
done
