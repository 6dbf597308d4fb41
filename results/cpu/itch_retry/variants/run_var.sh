#!/usr/bin/env bash
# usage: run_var.sh SRC_DIR TAG "DYAW:DPITCH,.." SEED..: assisted itch episodes on SEEDs with the shipped
# checkpoint, SRC_DIR being src/ of 7993d0e with ../variants.patch applied (ITCH_RETRY: the retries in order,
# degrees added to the approach's yaw and pitch); writes TAG.jsonl beside this script (../diag_seeds.py's lines).
src=$1; tag=$2; retry=$3; shift 3
here=$(cd "$(dirname "$0")" && pwd)
ITCH_RETRY=$retry PYTHONPATH=$src OMP_NUM_THREADS=1 /work/main/.venv/bin/python "$here/../diag_seeds.py" \
  itch_scratch /work/main/checkpoints/cpu/itch_scratch "$@" > "$here/$tag.jsonl"
