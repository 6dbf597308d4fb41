#!/bin/bash
# Session 30: where the nut models close, on 20 dev scenes (3000000-19), at the evaluation's setting (T_e = 40,
# --through-event 80), against the 50 demos; RUN is runs/nut/RUN/last.
export PYTHONPATH=/work/exp30/src
cd /work/exp30
/work/main/.venv/bin/python scripts/phases.py nut_round runs/nut/$1/last --data data/nut_round.hdf5 --seeds 3000000 3000019 \
  --t-execute 40 --through-event 80 --json out/phases_nut_$1_dev.json
echo PHASES_DONE
