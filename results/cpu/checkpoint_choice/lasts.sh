#!/bin/bash
# The fresh run's last checkpoint of each other task alone on Table 1's scenes; LANE 0 or 1 (one per core).
cd /work/exp24
if [ "$1" = 0 ]; then
  bash evalck.sh /work/exp24/last900 kit_hexagon eval_last_kit_hexagon
  bash evalck.sh /work/exp24/last900 bowl_in_drawer eval_last_bowl_in_drawer
  bash evalck.sh /work/exp24/last900 itch_scratch eval_last_itch_scratch 2000000 57
else
  bash evalck.sh /work/exp24/last900 nut_round eval_last_nut_round
  bash evalck.sh /work/exp24/last900 drinking eval_last_drinking
fi
