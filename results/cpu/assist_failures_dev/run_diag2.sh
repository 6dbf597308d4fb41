#!/usr/bin/env bash
# usage: run_diag2.sh SRC_DIR TAG SEED_START TASK.. : 30 dev scenes from SEED_START, assisted, shipped checkpoints
src=$1; tag=$2; s0=$3; shift 3
for t in "$@"; do
  PYTHONPATH=$src OMP_NUM_THREADS=1 /work/main/.venv/bin/python /work/exp31/diag.py $t /work/main/checkpoints/cpu/$t $s0 30 > /work/exp31/${t}_${tag}_${s0}.jsonl
done
