#!/bin/bash
# Timed run of `assistive-teleop reproduce --preset cpu` from this snapshot of commit 7862538.
cd /work/snap23
export PYTHONPATH=/work/snap23/src
echo "start $(date -u +%FT%TZ)" >> spans.log
( while true; do date -u +%FT%TZ > heartbeat; sleep 30; done ) &
HB=$!
/work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" \
  reproduce --preset cpu --out runs/reproduce --results results/cpu --ship-to ship
RC=$?
kill $HB
echo "end rc=$RC $(date -u +%FT%TZ)" >> spans.log
