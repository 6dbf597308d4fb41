#!/bin/bash
# Session 29: one round of assisted collection on drinking (DAgger-style recovery data from the model's own
# rollouts), then fine-tuning on demos + corrections and select on 20 dev scenes; and the control (as much
# fine-tuning on the demos alone). Code: /work/main's src at c6cb498 in /work/exp29/src.
export PYTHONPATH=/work/exp29/src
M=/work/main
W=/work/exp29
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
START=/work/exp26/runs/horizon/drinking/tau20/best   # session 26: 35 demos, --horizon-tau 20, step 2000, dev 0/20
DEMOS=/work/exp26/data/drinking.hdf5                  # seeds 0-34
case $1 in
collect)
  stamp "collect"
  A collect --task drinking --episodes 35 --seed 300 --out data/assisted_drinking.hdf5 --assist-checkpoint $START \
    --nudge-from-here --t-execute 10 --summary-json out/collect_assisted_drinking.json --workers 2
  A inspect data/assisted_drinking.hdf5 > out/inspect_assisted_drinking.txt
  stamp "collect done";;
round|roundhist|control)
  run=runs/$1/drinking
  data="$DEMOS"; extra=""
  [ $1 = round ] && data="$DEMOS data/assisted_drinking.hdf5" && extra="--takeover-context 0 --robot-weight 0"
  # whole assisted episodes: the model's own steps before the take-over stay as the history, weight 0
  [ $1 = roundhist ] && data="$DEMOS data/assisted_drinking.hdf5" && extra="--robot-weight 0 --stop-at-ignored"
  stamp "$1 train"
  A finetune --init $START --data $data --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 \
    --keep-every 200 --horizon-tau 20 $extra
  stamp "$1 select"
  A select --run $run --tasks drinking --episodes 20 --workers 1
  stamp "$1 done";;
esac
