#!/usr/bin/env bash
# The joint-lock count on the dev failures of run_diag.sh's base runs and as many of their successes (the first).
py() { PYTHONPATH=/work/exp31/base/src OMP_NUM_THREADS=1 /work/main/.venv/bin/python /work/exp31/joint_lock.py "$@"; }
if [ "$1" = a ]; then
  py itch_scratch 3000001 3000013 3000014 3000015 3000020 3000000 3000002 3000003 3000004 3000005
  py bowl_in_drawer 3000000 3000001
  py nut_round 3000011 3000014 3000016 3000029 3000000 3000001 3000002 3000003
else
  py kit_hexagon 3000002 3000003 3000012 3000014 3000015 3000022 3000024 3000025 3000026 \
    3000000 3000001 3000004 3000005 3000006 3000007 3000008 3000009 3000010
fi
