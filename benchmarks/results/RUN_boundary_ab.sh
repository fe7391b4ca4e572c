#!/bin/bash
# Per-iteration cost before/after the boundary checks of issue 22 (branch boundary), interleaved A/B under the bench lock:
# main (git archive main -> /tmp/vfplan-main) vs the branch (git archive HEAD -> /tmp/vfplan-new), 3 x --quick each.
# Outputs: benchmarks/results/boundary_ab/ab_{base,new}_{1,2,3}.txt (measured at main e11be80 vs boundary 2c02857).
set -e
rm -rf /tmp/vfplan-main /tmp/vfplan-new && mkdir -p /tmp/vfplan-main /tmp/vfplan-new
git archive main | tar -x -C /tmp/vfplan-main
git archive HEAD | tar -x -C /tmp/vfplan-new
mkdir -p benchmarks/results/boundary_ab
flock /tmp/vfplan-bench.lock bash -c '
out=benchmarks/results/boundary_ab
for i in 1 2 3; do
  .venv/bin/python /tmp/vfplan-main/benchmarks/iteration_cost.py --quick > $out/ab_base_$i.txt 2>&1
  .venv/bin/python /tmp/vfplan-new/benchmarks/iteration_cost.py --quick > $out/ab_new_$i.txt 2>&1
done'
