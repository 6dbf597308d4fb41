#!/bin/bash
# Session 25: the fresh run's fine-tunings again (same pretrained model, demos, flags, seed, and each run's own
# step count in place of its 12-min budget), keeping the weights every 100 steps (--keep-every 100).
# Code: a copy of /work/main's working tree at the start of session 25 (keep_every added), in /work/exp25/src.
export PYTHONPATH=/work/exp25/src
cd /work/snap23
R=runs/reproduce/cpu/checkpoints/finetuned
for t in "$@"; do
  cmd=$(python3 -c "
import json, shlex
c = json.load(open('$R/$t/last/config.json'))['training']
a = shlex.split(c['command'])[1:]
i = a.index('--time-budget-min'); del a[i:i+2]
i = a.index('--budget-clock'); del a[i:i+2]
i = a.index('--out'); a[i+1] = '/work/exp25/ft/$t'
print(shlex.join(a + ['--steps', str(c['steps']), '--keep-every', '100']))")
  echo "=== $t start $(date -u +%FT%TZ): $cmd"
  /work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" $cmd 2>&1 | tr '\r' '\n' | grep -v "it/s" | tail -n 2
  echo "=== $t done $(date -u +%FT%TZ)"
done
