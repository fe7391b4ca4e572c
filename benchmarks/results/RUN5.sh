#!/usr/bin/env bash
# The soak again after the last collision-layer change (from the repository root; RUN.sh's first
# soak ran before it).
set -u
.venv/bin/python -m benchmarks soak --per-robot 300 --json benchmarks/results/soak300.json \
    > benchmarks/results/soak300.log 2>&1
