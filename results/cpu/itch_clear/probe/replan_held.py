"""usage: replan_held.py: expert episodes on itch scenes 0-15; at approach_itch (the tool in the hand) the expert
re-plans, as the retry does; prints the re-plan's first segment and how far its grasp point moved."""

import numpy as np
from assistive_teleop import geometry as geo
from assistive_teleop.experts import make_expert
from assistive_teleop.sim import make_task

t = make_task("itch_scratch", seed=17)
for seed in range(0, 16):
    t.reset(seed)
    ex = make_expert("itch_scratch", seed=seed)
    ex.reset(t)
    for _ in range(600):
        t.step(ex.act(t))
        if ex.phase == "approach_itch":
            break
    if ex.phase != "approach_itch":
        print(seed, "no approach")
        continue
    local = ex._grasp_local.copy()
    ex.reset(t)
    print(seed, t.itch, "after re-plan:", ex.segments[0].name, "local moved", np.round(ex._grasp_local - local, 3))
