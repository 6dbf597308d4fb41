#!/bin/bash
# Session 26: are pretrained models ahead of scratch ones when both are chosen by rollouts? Stack and drawer
# (the tasks whose models work alone), exactly the jobs `reproduce --preset cpu --select-episodes 20` runs for
# them, except that the pretrained model is the shipped checkpoints/cpu/pretrained (the fresh run's is gone):
# demos (35, seeds 0-), a fine-tuned and a scratch model (12 CPU-minutes, one thread, weights kept every 200
# steps), `select` on 20 dev scenes (seeds 3000000-), then Table 1's 50 scenes (seeds 2000000-) alone with the
# chosen and with the validation-picked model.
# Code: a copy of /work/main's src at commit 2ff77e6 in /work/exp26/src. Usage: run.sh LANE (0 or 1).
export PYTHONPATH=/work/exp26/src
M=/work/main
W=/work/exp26
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
lane=$1
for t in stack drawer_open; do
  if [ $lane = 0 ]; then  # lane 0 collects the demos; lane 1 waits for them
    [ -f data/$t.done ] || { stamp "$t demos start"; A collect --task $t --episodes 35 --seed 0 --out data/$t.hdf5; touch data/$t.done; stamp "$t demos done"; }
    kind=finetune; model=finetuned; init="--init $M/checkpoints/cpu/pretrained"
  else
    while [ ! -f data/$t.done ]; do sleep 10; done
    kind=train; model=scratch; init=""
  fi
  run=runs/$model/$t
  stamp "$t $model train start"
  A $kind $init --data data/$t.hdf5 --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200
  stamp "$t $model train done"
  A select --run $run --tasks $t --episodes 20 --workers 1
  stamp "$t $model select done"
done
for t in stack drawer_open; do
  if [ $lane = 0 ]; then model=finetuned; mode=auto_pretrained; else model=scratch; mode=auto_scratch; fi
  run=runs/$model/$t
  A eval --checkpoint $run --tasks $t --modes auto_pretrained --episodes 50 --seed-start 2000000 --workers 1 --out table1/$t/$model/selected
  stamp "$t $model eval selected done"
  if [ -d $run/best_by_valid ]; then
    A eval --checkpoint $run/best_by_valid --tasks $t --modes auto_pretrained --episodes 50 --seed-start 2000000 --workers 1 --out table1/$t/$model/by_valid
    stamp "$t $model eval by_valid done"
  fi
done
