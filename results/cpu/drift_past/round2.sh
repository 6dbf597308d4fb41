#!/bin/bash
# Session 29: round 2 on drinking. Round 1's model (runs/round/drinking/best, the app's recipe) collects 35 more
# new scenes (400-434); it is fine-tuned on the demos + both collections; the control fine-tunes round 1's
# control on the demos alone as long. Code: /work/main's src at c6cb498 in /work/exp29/src.
export PYTHONPATH=/work/exp29/src
M=/work/main
W=/work/exp29
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
DEMOS=/work/exp26/data/drinking.hdf5
case $1 in
round2)
  stamp "collect"
  A collect --task drinking --episodes 35 --seed 400 --out data/assisted2_drinking.hdf5 --assist-checkpoint runs/round/drinking/best \
    --nudge-from-here --t-execute 10 --summary-json out/collect_assisted2_drinking.json --workers 2
  A inspect data/assisted2_drinking.hdf5 > out/inspect_assisted2_drinking.txt
  init=runs/round/drinking/best; data="$DEMOS data/assisted_drinking.hdf5 data/assisted2_drinking.hdf5"
  extra="--takeover-context 0 --robot-weight 0";;
control2)
  init=runs/control/drinking/best; data="$DEMOS"; extra="";;
esac
run=runs/$1/drinking
stamp "$1 train"
A finetune --init $init --data $data --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 \
  --keep-every 200 --horizon-tau 20 $extra
stamp "$1 select"
A select --run $run --tasks drinking --episodes 20 --workers 1
stamp "$1 done"
