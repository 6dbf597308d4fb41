#!/bin/bash
# Session 26: evals.sh for each RUN once its selection.json exists: RUN (the chosen model) and, where the choice
# changed, RUN/best_by_valid (the validation pick), into table1/<RUN without runs/>/{selected,best_by_valid}.
# Usage: evals_after.sh RUN ...
cd /work/exp26
for run in "$@"; do
  while [ ! -f $run/selection.json ]; do sleep 15; done
  jobs="$run:table1/${run#runs/}/selected"
  [ -d $run/best_by_valid ] && jobs="$jobs $run/best_by_valid:table1/${run#runs/}/best_by_valid"
  bash evals.sh $jobs
done
