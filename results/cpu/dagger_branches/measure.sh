#!/bin/bash
# Session 30: the drift measure and where the hand closes, on 12 dev demos, for a branch model's pick
# (runs/RUN/drinking/best, as select left it), as session 29's mixed2.sh and phases3.sh did for its rounds.
export PYTHONPATH=/work/exp30/src
M=/work/main
cd /work/exp30
r=$1
$M/.venv/bin/python scripts/forecast_points.py runs/$r/drinking/best --data /work/exp26/devdemos/drinking.hdf5 --episodes 12 --closed-loop --json out/fpmix_${r}_drinking_dev.json
$M/.venv/bin/python scripts/phases.py drinking runs/$r/drinking/best --data /work/exp26/devdemos/drinking.hdf5 --seeds 3000000 3000011 --json out/phases_${r}_dev.json
echo MEASURE_DONE
