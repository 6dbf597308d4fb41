#!/bin/bash
# Each kept stack model alone on 20 dev scenes (seeds 3000000-), as soon as it exists.
export PYTHONPATH=/work/snap23/src
cd /work/exp24
for k in $(seq 100 100 1300); do
  while [ ! -f ck/stack_$k/stack/model.safetensors ]; do sleep 10; done
  /work/main/.venv/bin/python -c "import sys; from assistive_teleop.cli import main; sys.argv[0]='assistive-teleop'; sys.exit(main())" \
    eval --checkpoint ck/stack_$k --tasks stack --modes auto_pretrained --episodes 20 --seed-start 3000000 --workers 1 --out dev/stack_$k > /dev/null 2>&1
  echo "$k $(python3 -c "import json; print(json.load(open('dev/stack_$k/results.json'))['tasks']['stack']['auto_pretrained']['success_rate'])") $(date -u +%FT%TZ)"
done
