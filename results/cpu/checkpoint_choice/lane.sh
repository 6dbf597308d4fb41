#!/bin/bash
# Session 24: does the fresh run's auto 0.00 on A and D come from its ~900 steps? Same fine-tuning as the
# reproduce job (same pretrained model, demos, flags, seed) but for a fixed 1300 steps (session 5's count).
TASK=$1; STEPS=${2:-1300}
R=/work/snap23/runs/reproduce/cpu
OUT=/work/exp24/s$STEPS
cd /work/exp24
export PYTHONPATH=/work/snap23/src
A() { /work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@"; }
echo "=== $TASK start $(date -u +%FT%TZ)"
A finetune --init $R/checkpoints/pretrained/best --data $R/data/$TASK.hdf5 --out $OUT/finetuned/$TASK --preset cpu --steps $STEPS --warmup-steps 0 --seed 0 --threads 1 --object-loss --human-weight 2.0 --pre-intervention-s 10.0 --nudge-s 0.0 --max-intervention-s 0.0 --robot-weight 1.0 --collected-gripper-weight 1.0 --collected-action-weight 1.0 --no-stop-at-ignored --no-condition-on-actor --no-offset-embedding --no-object-pointer --no-pointer-in-object-frame --pointer-lr-scale 1.0 --window-anchor start --pad-start 0 2>&1 | tr '\r' '\n' | grep -v "it/s" 
echo "=== $TASK trained $(date -u +%FT%TZ)"
A eval --checkpoint $OUT/finetuned --tasks $TASK --modes auto_pretrained --episodes 50 --seed-start 2000000 --workers 1 --out $OUT/eval/$TASK 2>&1 | tr '\r' '\n' | grep -v "ep/s\|ep\]"
echo "=== $TASK done $(date -u +%FT%TZ)"
