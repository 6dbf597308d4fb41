#!/bin/bash
# Session 26, second round of run.sh (same code, /work/exp26/src_h; same recipe): fine-tuned and scratch models
# with --horizon-tau, then `select` on 20 dev scenes; then chosen models on Table 1's 50 scenes alone.
# Usage: run2.sh JOB ...  with JOB = TASK:TAU:finetuned|scratch (train and select), or eval:RUN[:SUBDIR] (RUN/SUBDIR
# alone on TASK's Table-1 scenes, seeds 2000000-; RUN's task is read from its path runs/horizon/TASK/...).
export PYTHONPATH=/work/exp26/src_h
M=/work/main
cd /work/exp26
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it\]\|it/s\|s/it\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
for job in "$@"; do
  IFS=: read -r a b c <<< "$job"
  if [ "$a" = eval ]; then
    t=$(echo $b | cut -d/ -f3); ck=$b${c:+/$c}
    A eval --checkpoint $ck --tasks $t --modes auto_pretrained --episodes 50 --seed-start 2000000 --workers 1 --out table1/${b#runs/}/${c:-selected}
    stamp "eval $ck done"
    continue
  fi
  t=$a; tau=$b; kind=$c
  while [ ! -f data/$t.done ]; do sleep 10; done
  if [ $kind = finetuned ]; then cmd="finetune --init $M/checkpoints/cpu/pretrained"; run=runs/horizon/$t/tau$tau; else cmd=train; run=runs/horizon/$t/scratch_tau$tau; fi
  stamp "$t tau $tau $kind train start"
  A $cmd --data data/$t.hdf5 --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200 --horizon-tau $tau
  stamp "$t tau $tau $kind train done"
  A select --run $run --tasks $t --episodes 20 --workers 1
  stamp "$t tau $tau $kind select done"
done
