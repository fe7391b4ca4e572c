#!/bin/sh
# Issue 23: vfplan run's defaults (vf-safe) with the joint push at 200 N m (the second point of its sweep; RUN20: 100 N m within 0.3 rad of a
# position limit, in the end effector's null space; commit in dynamic_v11/commit.txt), on the complete sets
# (ready-crossing 40 and random 50 per robot), both robots, 250 Hz, 20 s, the sound space-time judge with
# self-collision.  NEO's and vf-paper's records are RUN16's (via dynamic_v8), copied into runs.jsonl before this ran
# (this script asks for vf-safe only): neither uses the push (vf-paper: the paper profile's push is 0, and its
# outcomes were checked unchanged by the cycle's trimming on 6 problems).  The two families ran at once (one
# process each): the cycle-time columns are load-polluted (RUN21_timing.sh measures those alone).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v11
nice -n 5 .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --methods vf-safe --duration 20 --out $OUT/ready --resume >> $OUT/log_ready.txt 2>&1 &
nice -n 5 .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda \
    --methods vf-safe --duration 20 --out $OUT/random --resume >> $OUT/log_random.txt 2>&1 &
wait
