#!/bin/bash
# Session 29: session 28's three-demo test (results/cpu/closed_loop_drift/memo.sh) with extra flags, then the
# closed-loop drift measure. Usage: memo.sh TASK TAG "FLAGS". Code: /work/main's src+scripts at c6cb498 in /work/exp29.
export PYTHONPATH=/work/exp29/src
M=/work/main
W=/work/exp29
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
t=$1; tag=$2; flags=${3:-}
run=runs/memo3/$tag/$t
stamp "$t train"
A finetune --init $M/checkpoints/cpu/pretrained --data data/memo3/$t.hdf5 --out $run --preset cpu --time-budget-min 10 --budget-clock cpu --threads 1 --keep-every 200 --patience 0 $flags
stamp "$t phases"
for c in last best; do
  $M/.venv/bin/python scripts/phases.py $t $run/$c --data data/memo3/$t.hdf5 --seeds 0 3 --json $run/phases_$c.json
  $M/.venv/bin/python scripts/forecast_points.py $run/$c --data data/memo3/$t.hdf5 --split train --episodes 3 --closed-loop --json out/fpcl_memo3_${tag}_${t}_$c.json
done
stamp "$t done"
