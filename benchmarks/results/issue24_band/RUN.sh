#!/bin/sh
# Issue 24: the hybrid band's own boolean checks through the sphere filter (engine/band.py). Before: main at
# 1e9889b (a git archive of it, imported first through PYTHONPATH with python -P); after: the working tree.
# MotionBenchMaker, 3 families x 5 problems per robot, ompl/plain/hybrid, one round, under the bench lock.
set -e
OUT=benchmarks/results/issue24_band
MAIN_SRC=${MAIN_SRC:-/tmp/band/main-src}
mkdir -p "$MAIN_SRC" && git archive 1e9889b | tar -x -C "$MAIN_SRC"
DATA=$(cd ../shared/data/motionbenchmaker && pwd)
for robot in panda ur5; do
    for src in before after; do
        pp=$([ "$src" = before ] && echo "$MAIN_SRC" || echo "$PWD")
        flock /tmp/vfplan-bench.lock env PYTHONPATH="$pp" .venv/bin/python -P -c \
            "from vfplan_pin.cli import console_main; console_main()" bench mbm --robot "$robot" \
            --families bookshelf_small,box,table_pick --limit 5 --methods ompl,plain,hybrid --data "$DATA" \
            --out "$OUT/mbm_${src}_${robot}" --quiet
    done
done
