#!/bin/bash
# Session 29: where the hand closes on dev scenes, round 2's model and its control (their validation picks).
export PYTHONPATH=/work/exp29/src
M=/work/main
cd /work/exp29
r=$1
$M/.venv/bin/python scripts/phases.py drinking runs/$r/drinking/best --data /work/exp26/devdemos/drinking.hdf5 --seeds 3000000 3000011 --json out/phases_${r}_dev.json
echo PHASES_DONE
