#!/bin/bash
# Session 30: DAgger branches on drinking. Session 26's drinking model (the driver and init of session 29's
# rounds) drives 35 new scenes (500-534) for K = 10, 30, 50, 70 or 90 steps, unjudged; then the simulated
# operator takes over for good and finishes with its expert (collect --takeover-at). Fine-tuned on demos +
# branches as session 29's rounds were (12 CPU-min, --horizon-tau 20), then select on the 20 dev scenes.
# Code: /work/main's src at the commit that added --takeover-at, in /work/exp30/src.
export PYTHONPATH=/work/exp30/src
M=/work/main
W=/work/exp30
cd $W
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
START=/work/exp26/runs/horizon/drinking/tau20/best   # session 26: 35 demos, --horizon-tau 20, step 2000, dev 0/20
DEMOS=/work/exp26/data/drinking.hdf5                  # seeds 0-34
case $1 in
collect)
  stamp "collect"
  A collect --task drinking --episodes 35 --seed 500 --out data/branches_drinking.hdf5 --assist-checkpoint $START \
    --nudge-from-here --t-execute 10 --takeover-at 10 30 50 70 90 --summary-json out/collect_branches_drinking.json \
    --workers 2
  A inspect data/branches_drinking.hdf5 > out/inspect_branches_drinking.txt
  stamp "collect done";;
branchhist|branchcut)
  run=runs/$1/drinking
  data="$DEMOS data/branches_drinking.hdf5"
  # branchhist: whole episodes, the model's own steps stay as history, out of the loss (session 29's roundhist)
  extra="--robot-weight 0 --stop-at-ignored"
  # branchcut: cut at the take-over (session 29's round, the app's recipe)
  [ $1 = branchcut ] && extra="--takeover-context 0 --robot-weight 0"
  stamp "$1 train"
  A finetune --init $START --data $data --out $run --preset cpu --time-budget-min 12 --budget-clock cpu --threads 1 \
    --keep-every 200 --horizon-tau 20 $extra
  stamp "$1 select"
  A select --run $run --tasks drinking --episodes 20 --workers 1
  stamp "$1 done";;
esac
