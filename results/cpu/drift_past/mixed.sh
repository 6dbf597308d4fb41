#!/bin/bash
# Session 29: forecast_points --closed-loop with the mixed histories (scripts2/forecast_points.py = /work/main's at
# the commit after c6cb498) on the memo models and session 26's dev models.
export PYTHONPATH=/work/exp29/src
M=/work/main
cd /work/exp29
FP="$M/.venv/bin/python scripts2/forecast_points.py"
$FP /work/exp28/runs/memo3/fctau20lr15/drinking/last --data data/memo3/drinking.hdf5 --split train --episodes 3 --closed-loop --json out/fpmix_memo3_fctau20lr15_drinking_last.json
$FP runs/memo3/bfdrift5/drinking/last --data data/memo3/drinking.hdf5 --split train --episodes 3 --closed-loop --json out/fpmix_memo3_bfdrift5_drinking_last.json
$FP /work/exp26/runs/finetuned/stack/best --data /work/exp26/devdemos/stack.hdf5 --episodes 12 --closed-loop --json out/fpmix_s26_stack_dev.json
$FP /work/exp26/runs/horizon/drinking/tau20/best --data /work/exp26/devdemos/drinking.hdf5 --episodes 12 --closed-loop --json out/fpmix_s26_drinking_tau20_dev.json
echo MIXED_DONE
