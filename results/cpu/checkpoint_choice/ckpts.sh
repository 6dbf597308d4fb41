#!/bin/bash
# The fresh run's stack fine-tuning again (same pretrained model, demos, flags, seed), stopped and resumed every
# 100 steps so that each step's weights are kept: ck/stack_<k>/stack is the model after k steps.
R=/work/snap23/runs/reproduce/cpu
export PYTHONPATH=/work/snap23/src
cd /work/exp24
for k in $(seq 100 100 1300); do
  /work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" \
   finetune --init $R/checkpoints/pretrained/best --data $R/data/stack.hdf5 --out /work/exp24/chain/stack --preset cpu --steps $k --warmup-steps 0 --seed 0 --threads 1 --object-loss --human-weight 2.0 --pre-intervention-s 10.0 --nudge-s 0.0 --max-intervention-s 0.0 --robot-weight 1.0 --collected-gripper-weight 1.0 --collected-action-weight 1.0 --no-stop-at-ignored --no-condition-on-actor --no-offset-embedding --no-object-pointer --no-pointer-in-object-frame --pointer-lr-scale 1.0 --window-anchor start --pad-start 0 2>&1 | tr '\r' '\n' | grep -v "it/s" | tail -n 1
  mkdir -p ck/stack_$k && rm -rf ck/stack_$k/stack && cp -r chain/stack/last ck/stack_$k/stack && rm -f ck/stack_$k/stack/optimizer.safetensors
  echo "saved $k $(date -u +%FT%TZ)"
done
