#!/bin/bash
# Session 25: `assistive-teleop select` on each of the fresh run's fine-tunings as `reproduce --select-episodes 20`
# would run it (candidates: the weights kept every 200 steps, the validation pick best/, last/; 20 dev scenes,
# seeds 3000000-), each task as soon as its fine-tuning (ft.sh) is done; then, if the choice changed, the chosen
# model on Table 1's 50 scenes (57 for itch_scratch), alone and with the simulated operator.
# Code: a copy of /work/main at commit "reproduce --select-episodes N" in /work/exp25/src_sel.
export PYTHONPATH=/work/exp25/src_sel
cd /work/exp25
A() { /work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" "$@"; }
LOG=$1; shift
for t in "$@"; do
  while ! grep -q "=== $t done" $LOG; do sleep 20; done
  run=sel/$t; rm -rf $run; mkdir -p $run/steps
  cp -r ft/$t/best $run/best; ln -s /work/exp25/ft/$t/last $run/last
  for k in 200 400 600 800; do ln -s /work/exp25/ft/$t/steps/step_$(printf %06d $k) $run/steps/; done
  echo "=== $t select start $(date -u +%FT%TZ)"
  A select --run $run --tasks $t --episodes 20 --workers 1 2>&1 | tr '\r' '\n' | grep -v "ep/s\|ep\]"
  echo "=== $t select done $(date -u +%FT%TZ)"
  if python3 -c "import json,sys; sys.exit(0 if json.load(open('$run/selection.json'))['changed'] else 1)"; then
    A eval --checkpoint $run --tasks $t --modes auto_pretrained assistive --episodes 50 --seed-start 2000000 --workers 1 --out table1/$t 2>&1 | tr '\r' '\n' | grep -v "ep/s\|ep\]"
    echo "=== $t eval done $(date -u +%FT%TZ)"
  fi
done
