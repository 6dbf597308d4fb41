#!/usr/bin/env bash
# usage: [S0=3000030] run_sweep.sh SRC_DIR OUT_DIR TAG "FIELD=VALUE .." TASK.. : 30 dev scenes from S0 (default
# 3000000), the shipped checkpoints; writes OUT_DIR/<task>_<tag>.jsonl (<task>_<tag>_<S0> for another S0)
src=$1; out=$2; tag=$3; cfg=$4; shift 4
s0=${S0:-3000000}; suffix=""; [ "$s0" != 3000000 ] && suffix="_$s0"
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
for t in "$@"; do
  # shellcheck disable=SC2086
  PYTHONPATH=$src OMP_NUM_THREADS=1 /work/main/.venv/bin/python "$here/sweep.py" "$t" /work/main/checkpoints/cpu/$t \
    "$s0" 30 $cfg > "$out/${t}_${tag}${suffix}.jsonl"
done
