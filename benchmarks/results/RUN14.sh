#!/bin/sh
# Issue 23, after the capture damping, the soft QP's priorities and arms_in_field (commit "Online hold and
# priorities"): vfplan run's defaults (vf-safe, the online profile) on both families, both robots, the first 30
# problems per robot and family, 250 Hz, 20 s, the sound space-time judge with self-collision.
# NEO's and vf-paper's records are RUN13's (benchmarks/results/dynamic_v3), copied into runs.jsonl before this
# ran (this script asks for vf-safe only): neither method's code changed since (the paper profile sets no capture damping, has no safety layer and
# keeps the arms in the field), and every outcome is simulated time, deterministic and seeded.  The two families
# ran at once (one process each) on the 2-core machine: the cycle-time columns are load-polluted; RUN16_timing.sh
# measures those alone.  --problems 40/50 with --resume completes the sets.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=benchmarks/results/dynamic_v4
N=${N:-30}
nice -n 5 .venv/bin/python -m benchmarks dynamic --families ready-crossing --robots ur5,panda --problems $N \
    --methods vf-safe --duration 20 --out $OUT/ready --resume >> $OUT/log_ready.txt 2>&1 &
nice -n 5 .venv/bin/python -m benchmarks dynamic --families random --robots ur5,panda --problems $N \
    --methods vf-safe --duration 20 --out $OUT/random --resume >> $OUT/log_random.txt 2>&1 &
wait
