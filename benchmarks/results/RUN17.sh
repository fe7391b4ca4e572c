#!/bin/sh
# Issue 23: vfplan run's defaults (vf-safe) after OnlineOptions.static_k_f_n (the static scene's Kf 100 N beside
# 300 N for the moving obstacles; commit in dynamic_v7/commit.txt), on the complete sets (ready-crossing 40 and
# random 50 per robot), both robots, 250 Hz, 20 s, the sound space-time judge with self-collision.
# NEO's and vf-paper's records are RUN16's (benchmarks/results/dynamic_v6), copied into runs.jsonl before this ran
# (this script asks for vf-safe only): neither method's code changed since (the paper profile's static_k_f_n is 0,
# its Kf for everything), and every outcome is simulated time, deterministic and seeded.  The two families ran at
# once (one process each): the cycle-time columns are load-polluted (RUN17_timing.sh measures those alone).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v7
nice -n 5 .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda \
    --methods vf-safe --duration 20 --out $OUT/ready --resume >> $OUT/log_ready.txt 2>&1 &
nice -n 5 .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda \
    --methods vf-safe --duration 20 --out $OUT/random --resume >> $OUT/log_random.txt 2>&1 &
wait
