#!/bin/bash
# Control for #6: fine-tune stack_scratch on its demos + 35 NEW expert demos (the assisted rounds' seeds 200-234)
cd /work/main
export PYTHONPATH=/work/snap5/src TQDM_MININTERVAL=30
A=".venv/bin/python -m assistive_teleop.cli"; R=results/cpu/continual_v5
mkdir -p $R
$A collect --task stack --episodes 35 --seed 200 --out runs/ship/stack_expert_200.hdf5 --workers 1 --summary-json $R/collect_expert.json
$A finetune --checkpoint checkpoints/cpu/stack_scratch --data runs/ship/stack.hdf5 runs/ship/stack_expert_200.hdf5 \
  --out runs/ship/stack_ft_expert200 --steps 320 --threads 1 --seed 0
$A eval --checkpoint runs/ship/stack_ft_expert200/best --scratch-checkpoint runs/ship/stack_ft_expert200/best \
  --tasks stack --episodes 50 --seed-start 1100000 --modes auto_scratch --workers 1 --out $R/expert_control_320
echo done
