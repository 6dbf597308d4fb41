#!/bin/bash
# Session 26: takes over a lane of run.sh / run2.sh / ../select_scratch/run.sh whose bash was stopped during
# a training, so that its Table-1 evaluations run in evals.sh instead (once): waits for the training of RUN to
# end, then runs the lane's `select` on it, exactly as the lane would have. Same code: /work/exp26/src_h.
# Usage: cont.sh RUN TASK
export PYTHONPATH=/work/exp26/src_h
cd /work/exp26
run=$1; t=$2
while pgrep -f -- "--out $run " > /dev/null; do sleep 10; done
echo "=== $run training ended $(date -u +%FT%TZ)"
/work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" \
  select --run $run --tasks $t --episodes 20 --workers 1 2>&1 | tail -n 20
echo "=== $run select done $(date -u +%FT%TZ)"
