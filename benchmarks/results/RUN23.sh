#!/bin/sh
# Issues 23/24: vfplan run's defaults (vf-safe) with the safety layer's convex pairs measured by the compiled GJK
# (vfplan_pin/model/gjk.py; commit in dynamic_v12/commit.txt), on the complete sets (ready-crossing 40 and random 50
# per robot), both robots, 250 Hz, 20 s, the sound space-time judge with self-collision.  NEO's and vf-paper's
# records are RUN16's (via dynamic_v10), copied into runs.jsonl before this ran (this script asks for vf-safe only):
# neither uses the safety layer's dampers (vf-paper: the paper profile has no layer; its guard is Coal's).  The two
# families ran at once (one process each): the cycle-time columns are load-polluted (RUN23_timing.sh measures those
# alone).  numba's caches were cleared first (a kernel calling gjk's from another module is not recompiled when
# only gjk.py changes).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v12
for fam in ready random; do
    mkdir -p $OUT/$fam
    [ -f $OUT/$fam/runs.jsonl ] || grep -v '"method": "vf-safe"' benchmarks/results/dynamic_v10/$fam/runs.jsonl > $OUT/$fam/runs.jsonl
done
nice -n 5 .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --methods vf-safe --duration 20 --out $OUT/ready --resume >> $OUT/log_ready.txt 2>&1 &
nice -n 5 .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda \
    --methods vf-safe --duration 20 --out $OUT/random --resume >> $OUT/log_random.txt 2>&1 &
wait
