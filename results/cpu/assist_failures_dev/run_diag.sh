#!/usr/bin/env bash
# usage: run_diag.sh SRC_DIR TAG TASK.. : dev scenes 3000000-29 assisted with the shipped checkpoints
src=$1; tag=$2; shift 2
for t in "$@"; do
  PYTHONPATH=$src OMP_NUM_THREADS=1 /work/main/.venv/bin/python /work/exp31/diag.py $t /work/main/checkpoints/cpu/$t 3000000 30 > /work/exp31/${t}_${tag}.jsonl
done
