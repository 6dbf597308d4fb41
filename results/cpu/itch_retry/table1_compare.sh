#!/usr/bin/env bash
# usage: table1_compare.sh RUN_DIR: Table 1's assistive column with RUN_DIR/table1_assistive (itch scratching)
# in place of session 32's itch cells, against session 32's seven (../operator_sweep_dev/table1_helped/).
here=$(cd "$(dirname "$0")" && pwd); helped=$here/../operator_sweep_dev/table1_helped
tmp=$(mktemp -d); cp -r "$helped"/. "$tmp"/; rm -rf "$tmp/itch_scratch"; cp -r "$1/table1_assistive" "$tmp/itch_scratch"
/work/main/.venv/bin/python "$here/../operator_sweep_dev/table1_compare.py" "$helped" "$tmp"; rm -rf "$tmp"
