#!/usr/bin/env bash
# usage: run.sh SRC_DIR OUT_DIR: the itch retry's measurements with the operator and expert of SRC_DIR, the
# shipped checkpoints, one lane per core: dev scenes 3000000-59 assisted (as ../operator_sweep_dev/run_sweep.sh
# runs them), then Table 1's itch scenes (2000000-2000056) assisted and manual, as `eval` runs them.
src=$1; out=$2
here=$(cd "$(dirname "$0")" && pwd)
sweep=$here/../operator_sweep_dev/run_sweep.sh
P=/work/main/.venv/bin/python
mkdir -p "$out"
bash "$sweep" "$src" "$out/episodes" dev "" itch_scratch &
S0=3000030 bash "$sweep" "$src" "$out/episodes" dev "" itch_scratch &
wait
for m in assistive manual; do
  PYTHONPATH=$src OMP_NUM_THREADS=1 $P -m assistive_teleop.cli eval --checkpoint /work/main/checkpoints/cpu \
    --tasks itch_scratch --episodes 57 --seed-start 2000000 --modes $m --workers 2 --out "$out/table1_$m" \
    > "$out/table1_$m.log" 2>&1
done
