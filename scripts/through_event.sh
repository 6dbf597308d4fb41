#!/usr/bin/env bash
# `eval --through-event N` against plain T_e, on one task's object-frame model (results/cpu/through_event/).
#
#   bash scripts/through_event.sh TASK N_DEMOS DEV_SETTINGS TABLE1_SETTINGS   # one lane per core
#   bash scripts/through_event.sh nut_round 50 "40:- 40:80 10:- 10:80 80:-" "40:80 40:- 80:-"
#
# A setting is T_E:N (N = "-": the paper's loop, no --through-event). The lane collects the task's
# demonstrations as reproduce's demos stage does (`collect --seed 0`), fine-tunes the shipped pretrained model
# for 930 optimiser steps with --pointer-in-object-frame (a fixed step count, not a CPU-minute budget, so the
# model does not depend on the machine's speed), evaluates auto_pretrained on the 20 dev scenes
# (seeds 3000000-3000019) at each DEV setting, then on Table 1's scenes (seeds 2000000-, 50, 57 for
# itch_scratch) at each TABLE1 setting. MODES="auto_pretrained assistive" evaluates more modes; SEED=K fine-tunes
# with seed K instead of 0 (the demonstrations stay seed 0's).
# Outputs under $R (default runs/through_event): data/, ft/, dev/TASK/teT_thN/, table1/TASK/teT_thN/.
# Resumable: a finished collection, training or evaluation is not redone.
set -euo pipefail
cd "$(dirname "$0")/.."
A=".venv/bin/assistive-teleop"
R="${R:-runs/through_event}"
MODES="${MODES:-auto_pretrained}"
SEED="${SEED:-0}"
if [ "${1:-}" = "--table" ]; then
  exec .venv/bin/python - "$R" "te${2%%:*}_th${2##*:}" "$3" "$2" <<'PY'
import sys
from pathlib import Path
from assistive_teleop.eval.report import read_episodes, write_report
root, setting, out, spec = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3]), sys.argv[4]
episodes = [e for p in sorted(root.glob(f"table1/*/{setting}/episodes.csv")) for e in read_episodes(p)]
meta = {"checkpoint": str(root / "ft"), "seeds": [2000000, 2000056], "t_execute_through_event": spec,
        "command": f"bash scripts/through_event.sh TASK N_DEMOS DEV '{spec}' && "
                   f"bash scripts/through_event.sh --table {spec} {out}"}
write_report(episodes, out, meta)
PY
fi
task=$1 n_demos=$2 dev=$3 table1=$4
mkdir -p "$R/data" "$R/ft" "$R/logs"
if [ ! -f "$R/data/$task.done" ]; then
  $A collect --task "$task" --episodes "$n_demos" --seed 0 --robot Panda --workers 1 --out "$R/data/$task.hdf5" \
    > "$R/logs/collect_$task.log" 2>&1
  touch "$R/data/$task.done"
fi
if [ ! -f "$R/ft/$task.done" ]; then
  $A finetune --init checkpoints/cpu/pretrained --data "$R/data/$task.hdf5" --out "$R/ft/$task" --preset cpu \
    --steps 930 --warmup-steps 0 --seed "$SEED" --threads 1 --pointer-in-object-frame > "$R/logs/ft_$task.log" 2>&1
  touch "$R/ft/$task.done"
fi
evaluate() {  # SCENES SEED_START EPISODES T_E N
  local d="$R/$1/$task/te$4_th$5" extra=""
  [ "$5" = - ] || extra="--through-event $5"
  [ -f "$d/results.json" ] && return 0
  # shellcheck disable=SC2086
  $A eval --checkpoint "$R/ft/$task" --tasks "$task" --episodes "$3" --seed-start "$2" --modes $MODES \
    --workers 1 --t-execute "$4" $extra --out "$d" > "$R/logs/$1_${task}_te$4_th$5.log" 2>&1
  echo "$task $1 $4:$5 done $(date)" >> "$R/logs/lanes.log"
}
for s in $dev; do evaluate dev 3000000 20 "${s%%:*}" "${s##*:}"; done
n=50; [ "$task" = itch_scratch ] && n=57
for s in $table1; do evaluate table1 2000000 "$n" "${s%%:*}" "${s##*:}"; done
