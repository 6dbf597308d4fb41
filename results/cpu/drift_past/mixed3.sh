#!/bin/bash
# Session 29: the drift measure on round 2's model and its control (their validation picks), 12 dev demos.
export PYTHONPATH=/work/exp29/src
M=/work/main
cd /work/exp29
FP="$M/.venv/bin/python scripts2/forecast_points.py"
for r in round2 control2; do
  $FP runs/$r/drinking/best --data /work/exp26/devdemos/drinking.hdf5 --episodes 12 --closed-loop --json out/fpmix_${r}_drinking_dev.json
done
echo MIXED3_DONE
