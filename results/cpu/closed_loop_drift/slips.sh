#!/bin/bash
# Session 28: DART-style demonstrations whose slips are masked out of the loss. Usage: slips.sh TASK SLIPS_M TAG "FLAGS"
# Collects 35 demos (seeds 0-34) with --slips, fine-tunes the shipped pretrained model for 12 CPU-minutes
# with FLAGS, then select on 20 dev scenes. Code: /work/main's src at commit 9505a41 in /work/exp28/src2.
export PYTHONPATH=/work/exp28/src2
M=/work/main
W=/work/exp28
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
t=$1; slips=$2; tag=$3; flags=$4
data=data/slips$slips/$t.hdf5
run=runs/$tag/finetuned/$t
stamp "$t collect"
A collect --task $t --episodes 35 --seed 0 --out $data --workers 1 --slips $slips --summary-json data/slips$slips/$t.json
stamp "$t train"
A finetune --init $M/checkpoints/cpu/pretrained --data $data --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 --keep-every 200 $flags
stamp "$t select"
A select --run $run --tasks $t --episodes 20 --workers 1
stamp "$t done"
