#!/bin/bash
# Session 27, rounds 3 and 4 (tags nopa; ptr, ptr_ramp20): as run.sh, with extra training flags. Usage: run3.sh TAG "FLAGS" MODEL:TASK ...
# (MODEL finetuned: from the shipped pretrained model; scratch: from nothing). Runs go to runs/TAG/MODEL/TASK.
# Code: a copy of /work/main's src at commit 8a3a0a9 in /work/exp27/src3.
export PYTHONPATH=/work/exp27/src3
M=/work/main
W=/work/exp27
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
tag=$1; flags=$2; shift 2
for j in "$@"; do
  model=${j%%:*}; t=${j#*:}
  if [ $model = finetuned ]; then kind=finetune; init="--init $M/checkpoints/cpu/pretrained"; else kind=train; init=""; fi
  run=runs/$tag/$model/$t
  stamp "$t $model $tag train start"
  A $kind $init --data data/$t.hdf5 --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200 $flags
  stamp "$t $model $tag train done"
  A select --run $run --tasks $t --episodes 20 --workers 1
  stamp "$t $model $tag select done"
done
