#!/bin/bash
# Session 26: the Table-1 evaluations of run.sh / run2.sh / ../select_scratch/run.sh, run as soon as their
# selections were done (the lanes' own evaluation steps were stopped so as not to run them twice): each
# checkpoint alone on its task's 50 Table-1 scenes (seeds 2000000-), T_e = 10. Same code: /work/exp26/src_h.
# Usage: evals.sh RUN_OR_CHECKPOINT:OUTDIR ...
export PYTHONPATH=/work/exp26/src_h
cd /work/exp26
for job in "$@"; do
  ck=${job%%:*}; out=${job##*:}
  t=$(echo $ck | cut -d/ -f3)  # runs/finetuned/TASK/..., runs/scratch/TASK/..., runs/horizon/TASK/...
  /work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" \
    eval --checkpoint $ck --tasks $t --modes auto_pretrained --episodes 50 --seed-start 2000000 --workers 1 --out $out 2>&1 | tr '\r' '\n' | tail -n 3
  echo "=== eval $ck done $(date -u +%FT%TZ)"
done
