#!/bin/bash
# Session 29: fine-tuning (or training) with extra flags, then select on 20 dev scenes. Usage: run.sh TAG "FLAGS" MODEL:TASK ...
# (MODEL finetuned: from the shipped pretrained model; scratch: from nothing). Runs go to runs/TAG/MODEL/TASK.
# Code: a copy of /work/main's src at commit c6cb498 in /work/exp29/src.
export PYTHONPATH=/work/exp29/src
M=/work/main
W=/work/exp29
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
tag=$1; flags=$2; shift 2
for j in "$@"; do
  model=${j%%:*}; t=${j#*:}
  if [ $model = finetuned ]; then kind=finetune; init="--init $M/checkpoints/cpu/pretrained"; else kind=train; init=""; fi
  run=runs/$tag/$model/$t
  stamp "$t $model $tag train start"
  A $kind $init --data /work/exp26/data/$t.hdf5 --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200 $flags
  stamp "$t $model $tag train done"
  A select --run $run --tasks $t --episodes 20 --workers 1
  stamp "$t $model $tag select done"
done
