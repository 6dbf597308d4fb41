#!/bin/bash
# Session 30: DAgger branches on nut assembly (B), the failing task whose models solve some dev scenes alone
# (session 20: 7 of 20 at T_e = 40 with --through-event 80). base: scripts/through_event.sh's recipe (50 demos,
# seed 0; 930 steps from the shipped pretrained model, object-frame pointer). branches: that model drives 35 new
# scenes (500-534) for K = 20, 60, 100, 140 or 180 steps at T_e = 40, then the operator finishes. Then 600 more
# steps from the base model on demos + branches (--robot-weight 0 --stop-at-ignored), against the control,
# 600 more steps on the demos alone; agg, base1, branchlo and controllo (below). Each model alone on 40 dev scenes (3000000-39) at T_e = 40 --through-event 80.
export PYTHONPATH=/work/exp30/src
M=/work/main
cd /work/exp30
A() { $M/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@" 2>&1 | tr '\r' '\n' | grep -v "it/s\|ep/s\|ep\]\|/it"; }
stamp() { echo "=== $* $(date -u +%FT%TZ)"; }
DEMOS=data/nut_round.hdf5
dev() {  # CKPT OUT
  A eval --checkpoint $1 --tasks nut_round --episodes 40 --seed-start 3000000 --modes auto_pretrained --workers 1 \
    --t-execute 40 --through-event 80 --out $2
}
case $1 in
base)
  stamp "demos"
  A collect --task nut_round --episodes 50 --seed 0 --robot Panda --workers 2 --out $DEMOS
  stamp "base train"
  A finetune --init $M/checkpoints/cpu/pretrained --data $DEMOS --out runs/nut/base --preset cpu --steps 930 \
    --warmup-steps 0 --seed 0 --threads 1 --pointer-in-object-frame
  stamp "branches"
  A collect --task nut_round --episodes 35 --seed 500 --out data/branches_nut_round.hdf5 --assist-checkpoint runs/nut/base/last \
    --nudge-from-here --t-execute 40 --takeover-at 20 60 100 140 180 --summary-json out/collect_branches_nut_round.json --workers 2
  A inspect data/branches_nut_round.hdf5 > out/inspect_branches_nut_round.txt
  stamp "base done";;
basedev)
  dev runs/nut/base/last runs/nut/dev/base;;
branch|control)
  data="$DEMOS"; extra=""
  [ $1 = branch ] && data="$DEMOS data/branches_nut_round.hdf5" && extra="--robot-weight 0 --stop-at-ignored"
  stamp "$1 train"
  A finetune --init runs/nut/base/last --data $data --out runs/nut/$1 --preset cpu --steps 600 --warmup-steps 0 \
    --seed 0 --threads 1 $extra
  stamp "$1 dev"
  dev runs/nut/$1/last runs/nut/dev/$1
  stamp "$1 done";;
agg|base1)
  # agg: DAgger's aggregate, retrained from the shipped pretrained model as base was (930 steps, seed 0) on the
  # demos + branches. base1: base's recipe with seed 1, for the spread between trainings.
  data="$DEMOS"; extra="--seed 1"
  [ $1 = agg ] && data="$DEMOS data/branches_nut_round.hdf5" && extra="--seed 0 --robot-weight 0 --stop-at-ignored"
  stamp "$1 train"
  A finetune --init $M/checkpoints/cpu/pretrained --data $data --out runs/nut/$1 --preset cpu --steps 930 \
    --warmup-steps 0 --threads 1 --pointer-in-object-frame $extra
  stamp "$1 dev"
  dev runs/nut/$1/last runs/nut/dev/$1
  stamp "$1 done";;
branchlo|controllo)
  # branch and control again at a tenth of the fine-tuning rate (1.5e-5 instead of base's 1.5e-4)
  data="$DEMOS"; extra=""
  [ $1 = branchlo ] && data="$DEMOS data/branches_nut_round.hdf5" && extra="--robot-weight 0 --stop-at-ignored"
  stamp "$1 train"
  A finetune --init runs/nut/base/last --data $data --out runs/nut/$1 --preset cpu --steps 600 --warmup-steps 0 \
    --seed 0 --threads 1 --lr 1.5e-5 $extra
  stamp "$1 dev"
  dev runs/nut/$1/last runs/nut/dev/$1
  stamp "$1 done";;
esac
