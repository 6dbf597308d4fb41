#!/usr/bin/env bash
# usage: table1_assist.sh SRC_DIR TAG TASK..: Table 1's assistive cells (seeds 2000000-, 50 scenes, 57 for
# itch_scratch) with the shipped checkpoints, one worker, the operator of SRC_DIR.
src=$1; tag=$2; shift 2
for t in "$@"; do
  n=50; [ "$t" = itch_scratch ] && n=57
  PYTHONPATH=$src OMP_NUM_THREADS=1 /work/main/.venv/bin/python -m assistive_teleop.cli eval \
    --checkpoint /work/main/checkpoints/cpu --tasks $t --episodes $n --seed-start 2000000 --modes assistive \
    --workers 1 --out /work/exp32/table1/$tag/$t > /work/exp32/table1_${tag}_${t}.log 2>&1
done
