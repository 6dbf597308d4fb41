#!/usr/bin/env bash
# Table 1's auto_pretrained column with the object pointer (session 7; results/cpu/table1_pointer/).
#
#   bash scripts/table1_pointer.sh TASK [TASK ...]     # run one lane per core, e.g. two halves of the tasks
#   MODES="auto_scratch assistive" bash scripts/table1_pointer.sh TASK ...   # other columns (default: auto_pretrained)
#   bash scripts/table1_pointer.sh --table             # then write the table from every finished evaluation
#   FRAME=object T_E=40 bash scripts/table1_pointer.sh TASK ...   # the variants (session 16), see below
#
# Each task: the shipped pretrained model fine-tuned on the task's demonstrations exactly as `reproduce`'s
# train/<task>/finetuned job does, plus --object-pointer; for auto_scratch, a model trained from scratch on the
# same demos under the same budget, as reproduce's train/<task>/scratch job does, plus --object-pointer; then
# evaluated on Table 1's scenes (seeds 2000000-, 50 per task, 57 for itch_scratch). Needs `reproduce --stages corpus pretrain demos` done under runs/reproduce.
# Resumable: a finished training or evaluation is not redone.
#
# Variants: FRAME=object fine-tunes with --pointer-in-object-frame instead (each object's offset turns with the
# object; results/cpu/table1_pointer_object/), under runs/ptr_object/cpu. T_E=N evaluates with --t-execute N
# (default the paper's 10) into eval_teN/. DATA=DIR takes the demonstrations from DIR/<task>.hdf5 instead of
# reproduce's data directory (they must be `collect --task TASK --seed 0 --episodes <the task's default>`, as
# reproduce's demos stage makes them), and INIT=CKPT starts from CKPT (e.g. checkpoints/cpu/pretrained).
set -euo pipefail
cd "$(dirname "$0")/.."
A=".venv/bin/assistive-teleop"
SRC=runs/reproduce/cpu
DATA="${DATA:-$SRC/data}"
INIT="${INIT:-$SRC/checkpoints/pretrained/best}"  # checkpoints/cpu/pretrained is the shipped copy of it
FRAME="${FRAME:-window}"
T_E="${T_E:-10}"
case "$FRAME" in
  window) R=runs/ptr/cpu; POINTER=--object-pointer; RESULTS=results/cpu/table1_pointer ;;
  object) R=runs/ptr_object/cpu; POINTER=--pointer-in-object-frame; RESULTS=results/cpu/table1_pointer_object ;;
  *) echo "FRAME must be window or object, got $FRAME" >&2; exit 2 ;;
esac
EVAL=eval; [ "$T_E" = 10 ] || { EVAL="eval_te$T_E"; RESULTS="${RESULTS}_te$T_E"; }
MODES="${MODES:-auto_pretrained}"
mkdir -p "$R/logs" "$R/finetuned" "$R/scratch"
if [ "${1:-}" = "--table" ]; then
  exec .venv/bin/python - "$R" "$EVAL" "$RESULTS" "FRAME=$FRAME T_E=$T_E" <<'PY'
import sys
from pathlib import Path
from assistive_teleop.eval.harness import MODES
from assistive_teleop.eval.report import read_episodes, write_report
root, evals, results, variant = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3]), sys.argv[4]
# Only <eval>/<task>/<mode>/: a directory set aside beside them (an older run) is not mixed in.
episodes = [e for p in sorted(root.glob(f"{evals}/*/*/episodes.csv")) if p.parent.name in MODES for e in read_episodes(p)]
meta = {"checkpoint": str(root / "finetuned"), "seeds": [2000000, 2000056],
        "command": f"{variant} bash scripts/table1_pointer.sh TASK ... && {variant} bash scripts/table1_pointer.sh --table"}
write_report(episodes, results, meta)
PY
fi
for task in "$@"; do
  n=50; [ "$task" = itch_scratch ] && n=57
  if [ ! -f "$R/finetuned/$task.done" ]; then
    $A finetune --init "$INIT" --data "$DATA/$task.hdf5" --out "$R/finetuned/$task" \
      --preset cpu --time-budget-min 12 --budget-clock cpu --warmup-steps 0 --seed 0 --threads 1 $POINTER \
      > "$R/logs/ft_$task.log" 2>&1
    touch "$R/finetuned/$task.done"
  fi
  if [[ " $MODES " == *" auto_scratch "* && ! -f "$R/scratch/$task.done" ]]; then
    $A train --data "$DATA/$task.hdf5" --out "$R/scratch/$task" \
      --preset cpu --time-budget-min 12 --budget-clock cpu --seed 0 --threads 1 $POINTER \
      > "$R/logs/scratch_$task.log" 2>&1
    touch "$R/scratch/$task.done"
  fi
  for mode in $MODES; do
    [ -f "$R/$EVAL/$task/$mode/results.json" ] && continue
    $A eval --checkpoint "$R/finetuned" --scratch-checkpoint "$R/scratch" --tasks "$task" --episodes "$n" \
      --seed-start 2000000 --modes "$mode" --workers 1 --t-execute "$T_E" --out "$R/$EVAL/$task/$mode" \
      > "$R/logs/${EVAL}_${task}_$mode.log" 2>&1
  done
  echo "$task done $(date)" >> "$R/logs/lanes.log"
done
