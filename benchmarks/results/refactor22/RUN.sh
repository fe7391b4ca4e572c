#!/usr/bin/env bash
# Issue 22's behaviour check: the same plans before the refactor (087c3c7, checked out in /tmp/x/old) and after.
# Outcomes only (status, success, iterations, lengths, path hashes); times are not compared.
set -euo pipefail
OLD=/tmp/x/old   # git archive 087c3c7 vfplan_pin scenarios | tar -x -C $OLD
PYTHONPATH=$OLD .venv/bin/python benchmarks/results/refactor22/behaviour.py $OLD > benchmarks/results/refactor22/behaviour_087c3c7.txt
.venv/bin/python benchmarks/results/refactor22/behaviour.py . > benchmarks/results/refactor22/behaviour_after.txt
for r in panda ur5; do
  PYTHONPATH=$OLD .venv/bin/python -m vfplan_pin.cli bench mbm --robot $r --limit 2 --methods vf,vf-exact,hybrid,ompl \
    --quiet --data ../shared/data/motionbenchmaker --out /tmp/x/mbm_old_$r
  .venv/bin/python -m vfplan_pin.cli bench mbm --robot $r --limit 2 --methods vf,vf-exact,hybrid,ompl --quiet \
    --out /tmp/x/mbm_new_$r
  python3 benchmarks/results/refactor22/mbm_compare.py /tmp/x/mbm_old_$r/results.json /tmp/x/mbm_new_$r/results.json \
    > benchmarks/results/refactor22/mbm_compare_$r.txt
done
