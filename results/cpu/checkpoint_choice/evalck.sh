#!/bin/bash
# evalck.sh CKROOT TASK OUT [SEED_START]: auto_pretrained on 50 scenes with the run's code.
export PYTHONPATH=/work/snap23/src
cd /work/exp24
echo "=== $2 $1 start $(date -u +%FT%TZ)"
/work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" \
  eval --checkpoint $1 --tasks $2 --modes auto_pretrained --episodes ${5:-50} --seed-start ${4:-2000000} --workers 1 --out $3 2>&1 | tr '\r' '\n' | grep -v "ep/s\|ep\]"
echo "=== $2 $1 done $(date -u +%FT%TZ)"
