#!/bin/bash
# Session 27: the EE positions forecast as carried on from the last observed step (--residual-ee), the jobs
# `reproduce --preset cpu --select-episodes 20` runs per task, from the shipped pretrained model (fine-tuned)
# or from nothing (scratch): 35 demos (session 26's, seeds 0-), 12 CPU-minutes on one thread, weights kept every
# 200 steps, `select` on 20 dev scenes (seeds 3000000-). Baselines: session 26's identical runs without the
# option (results/cpu/horizon_weight/, results/cpu/select_scratch/).
# Code: a copy of /work/main's src at commit afa3628 (before its rename of _carry_on to carry_on) in /work/exp27/src. Usage: run.sh LANE (0 or 1).
# Both lanes were stopped after their stack jobs (the option was not worth the rest); their runs were then moved
# to runs/ramp0/ (the residual without the ramp of round 2).
export PYTHONPATH=/work/exp27/src
M=/work/main
W=/work/exp27
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
lane=$1
if [ $lane = 0 ]; then jobs="finetuned:stack finetuned:drinking"; else jobs="scratch:stack finetuned:drawer_open"; fi
for j in $jobs; do
  model=${j%%:*}; t=${j#*:}
  if [ $model = finetuned ]; then kind=finetune; init="--init $M/checkpoints/cpu/pretrained"; else kind=train; init=""; fi
  run=runs/$model/$t
  stamp "$t $model train start"
  A $kind $init --data data/$t.hdf5 --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200 --residual-ee
  stamp "$t $model train done"
  A select --run $run --tasks $t --episodes 20 --workers 1
  stamp "$t $model select done"
done
