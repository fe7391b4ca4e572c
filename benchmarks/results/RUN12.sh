#!/bin/sh
# Issue 21: the space-time judge's cost, sampled (before) against sound (after), on the same 10 s run of
# dynamic_panda_walker, and cycle 0 with and without the warm-up before t = 0 (fresh processes).
# Under the machine-wide lock, nothing else timing.
flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/judge_cost.py --repeats 3 \
  --json benchmarks/results/judge_cost.json > benchmarks/results/judge_cost.txt 2>&1
