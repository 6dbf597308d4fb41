#!/usr/bin/env bash
# usage: run.sh SRC_DIR OUT_DIR: assisted dev episodes with the shipped checkpoints and robosuite OSC's null-space
# posture gain at $POSTURE_KP (default 40; sweep_kp.py), one lane per core: nut, kit, bowl, itch and drawer on 3000000-59, stack and
# drinking on 3000000-29; writes OUT_DIR/<task>_kp<KP>[_3000030].jsonl
here=$(cd "$(dirname "$0")" && pwd); src=$1; out=$2; mkdir -p "$out"
P=/work/main/.venv/bin/python; C=/work/main/checkpoints/cpu; KP=${POSTURE_KP:-40}
lane() { for ts in "$@"; do t=${ts%:*}; s=${ts#*:}; suf=""; [ "$s" != 3000000 ] && suf="_$s"
  POSTURE_KP=$KP PYTHONPATH=$src OMP_NUM_THREADS=1 $P "$here/sweep_kp.py" $t $C/$t $s 30 > "$out"/${t}_kp$KP$suf.jsonl 2> "$out"/${t}_kp$KP$suf.err; done; }
lane nut_round:3000000 nut_round:3000030 kit_hexagon:3000000 kit_hexagon:3000030 drawer_open:3000000 stack:3000000 &
lane bowl_in_drawer:3000000 bowl_in_drawer:3000030 itch_scratch:3000000 itch_scratch:3000030 drinking:3000000 drawer_open:3000030 &
wait; echo DONE $(date)
