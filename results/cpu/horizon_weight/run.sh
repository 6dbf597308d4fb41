#!/bin/bash
# Session 26: `finetune --horizon-tau TAU` (beyond the paper: a future step k steps after the forecast point
# weighs exp(-k/TAU) in the training loss). Each run is the fine-tuning `reproduce --preset cpu
# --select-episodes 20` makes (the shipped checkpoints/cpu/pretrained, 35 demos on seeds 0-, 12 CPU-minutes on
# one thread, weights kept every 200 steps), then `select` on 20 dev scenes (seeds 3000000-), which measures
# every kept checkpoint's success alone. TAU 0 is the baseline; stack's is ../select_scratch's finetuned run.
# Code: a copy of /work/main's src with --horizon-tau (commit "finetune --horizon-tau") in /work/exp26/src_h.
# Usage: run.sh TASK:TAU ... (one lane; the demos of TASK must be in /work/exp26/data or are collected).
export PYTHONPATH=/work/exp26/src_h
M=/work/main
cd /work/exp26
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
for job in "$@"; do
  t=${job%%:*}; tau=${job##*:}
  if [ ! -f data/$t.done ]; then
    if mkdir data/$t.lock 2>/dev/null; then
      A collect --task $t --episodes 35 --seed 0 --out data/$t.hdf5; touch data/$t.done
    fi
    while [ ! -f data/$t.done ]; do sleep 10; done
  fi
  run=runs/horizon/$t/tau$tau
  stamp "$t tau $tau train start"
  A finetune --init $M/checkpoints/cpu/pretrained --data data/$t.hdf5 --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200 --horizon-tau $tau
  stamp "$t tau $tau train done"
  A select --run $run --tasks $t --episodes 20 --workers 1
  stamp "$t tau $tau select done"
done
