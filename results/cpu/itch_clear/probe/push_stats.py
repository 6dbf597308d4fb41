import json, sys
import numpy as np

for path in sys.argv[1:]:
    for l in open(path):
        d = json.loads(l)
        mode, tool, ee, grip = np.array(d["mode"]), np.array(d["tool"]), np.array(d["ee"]), np.array(d["grip"])
        moved = np.linalg.norm(tool[:, :2] - tool[0, :2], axis=1)
        # "held": hand within 6 cm of the tool centre and the gripper partly closed
        held = (np.linalg.norm(ee - tool, axis=1) < 0.15) & (grip > 0.3)
        first_take = int(np.argmax(mode == 1)) if (mode == 1).any() else -1
        robot_push = np.where((mode == 0) & ~held & (moved > 0.02))[0]
        push_at = int(robot_push[0]) if len(robot_push) else -1
        moved_at_take = float(moved[first_take]) if first_take >= 0 else float("nan")
        print(
            d["seed"],
            "OK " if d["success"] else "FAIL",
            f"take {first_take:4d}",
            f"push>2cm {push_at:4d}",
            f"moved@take {100 * moved_at_take:5.1f} cm",
            f"max_robot_move {100 * moved[mode == 0].max() if (mode == 0).any() else 0:5.1f}",
            d["reasons"][:2],
        )
