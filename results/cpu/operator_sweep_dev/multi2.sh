#!/usr/bin/env bash
# usage: multi2.sh "TAG|CFG TASK.." ..
for job in "$@"; do
  spec=${job%% *}; tasks=${job#* }; tag=${spec%%|*}; cfg=${spec#*|}
  # shellcheck disable=SC2086
  bash ./run_sweep.sh ${SRC:-base/src} out "$tag" "$cfg" $tasks
done
