#!/bin/sh
# The sphere filter against Coal on >= 100,000 states per robot (not a timing run).
.venv/bin/python benchmarks/fast_validity_equivalence.py --out benchmarks/results/fast_validity_equivalence.txt
# Per-state validity cost on the edges OMPL checks (a timing run: under the machine-wide lock).
flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/collision.py --edges --problems 1 --repeats 3 --out benchmarks/results/collision_edges.txt
