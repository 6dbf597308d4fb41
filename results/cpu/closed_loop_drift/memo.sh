#!/bin/bash
# Session 28: can a model that has learned 3 demonstrations reproduce their own scenes in closed loop?
# Usage: memo.sh TASK NDEMOS MINUTES [TAG [FLAGS]]. Code: /work/main's src at HEAD (aab66be) copied into /work/exp28/src.
export PYTHONPATH=/work/exp28/src
M=/work/main
W=/work/exp28
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
t=$1; n=$2; min=$3; tag=${4:-base}; flags=${5:-}
run=runs/memo$n/$tag/$t
stamp "$t collect"
[ -f data/memo$n/$t.hdf5 ] || A collect --task $t --episodes $((n+1)) --seed 0 --out data/memo$n/$t.hdf5 --workers 1
stamp "$t train"
A finetune --init $M/checkpoints/cpu/pretrained --data data/memo$n/$t.hdf5 --out $run --preset cpu --time-budget-min $min --budget-clock cpu --threads 1 --keep-every 200 --patience 0 $flags
stamp "$t phases"
for c in last best; do
  $M/.venv/bin/python scripts/phases.py $t $run/$c --data data/memo$n/$t.hdf5 --seeds 0 $n --json $run/phases_$c.json
done
stamp "$t done"
