#!/usr/bin/env bash
# Table 1's auto_pretrained column with the object pointer (session 7; results/cpu/table1_pointer/).
#
#   bash scripts/table1_pointer.sh TASK [TASK ...]     # run one lane per core, e.g. two halves of the tasks
#   MODES="auto_scratch assistive" bash scripts/table1_pointer.sh TASK ...   # other columns (default: auto_pretrained)
#   bash scripts/table1_pointer.sh --table             # then write the table from every finished evaluation
#
# Each task: the shipped pretrained model fine-tuned on the task's demonstrations exactly as `reproduce`'s
# train/<task>/finetuned job does, plus --object-pointer; for auto_scratch, a model trained from scratch on the
# same demos under the same budget, as reproduce's train/<task>/scratch job does, plus --object-pointer; then
# evaluated on Table 1's scenes (seeds 2000000-, 50 per task, 57 for itch_scratch). Needs `reproduce --stages corpus pretrain demos` done under runs/reproduce.
# Resumable: a finished training or evaluation is not redone.
set -euo pipefail
cd "$(dirname "$0")/.."
A=".venv/bin/assistive-teleop"
SRC=runs/reproduce/cpu
R=runs/ptr/cpu
MODES="${MODES:-auto_pretrained}"
mkdir -p "$R/logs" "$R/finetuned" "$R/scratch"
if [ "${1:-}" = "--table" ]; then
  exec .venv/bin/python - "$R" <<'PY'
import sys
from pathlib import Path
from assistive_teleop.eval.harness import MODES
from assistive_teleop.eval.report import read_episodes, write_report
root = Path(sys.argv[1])
# Only eval/<task>/<mode>/: a directory set aside beside them (an older run) is not mixed in.
episodes = [e for p in sorted(root.glob("eval/*/*/episodes.csv")) if p.parent.name in MODES for e in read_episodes(p)]
meta = {"checkpoint": str(root / "finetuned"), "seeds": [2000000, 2000056],
        "command": "bash scripts/table1_pointer.sh TASK ... && bash scripts/table1_pointer.sh --table"}
write_report(episodes, Path("results/cpu/table1_pointer"), meta)
PY
fi
for task in "$@"; do
  n=50; [ "$task" = itch_scratch ] && n=57
  if [ ! -f "$R/finetuned/$task.done" ]; then
    $A finetune --init "$SRC/checkpoints/pretrained/best" --data "$SRC/data/$task.hdf5" --out "$R/finetuned/$task" \
      --preset cpu --time-budget-min 12 --budget-clock cpu --warmup-steps 0 --seed 0 --threads 1 --object-pointer \
      > "$R/logs/ft_$task.log" 2>&1
    touch "$R/finetuned/$task.done"
  fi
  if [[ " $MODES " == *" auto_scratch "* && ! -f "$R/scratch/$task.done" ]]; then
    $A train --data "$SRC/data/$task.hdf5" --out "$R/scratch/$task" \
      --preset cpu --time-budget-min 12 --budget-clock cpu --seed 0 --threads 1 --object-pointer \
      > "$R/logs/scratch_$task.log" 2>&1
    touch "$R/scratch/$task.done"
  fi
  for mode in $MODES; do
    [ -f "$R/eval/$task/$mode/results.json" ] && continue
    $A eval --checkpoint "$R/finetuned" --scratch-checkpoint "$R/scratch" --tasks "$task" --episodes "$n" \
      --seed-start 2000000 --modes "$mode" --workers 1 --out "$R/eval/$task/$mode" > "$R/logs/eval_${task}_$mode.log" 2>&1
  done
  echo "$task done $(date)" >> "$R/logs/lanes.log"
done
