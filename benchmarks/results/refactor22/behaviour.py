"""Print each (scenario, method)'s outcome: status, iterations, travel, clearance, a hash of the path."""
import hashlib
import sys
from pathlib import Path

import numpy as np

from vfplan_pin import build_problem, load_scenario, make_planner

root = Path(sys.argv[1])
for name in ("paper_task1", "paper_task2", "paper_task2_deep", "ur5_box", "panda_box"):
    pb = build_problem(load_scenario(root / "scenarios" / f"{name}.yaml"))
    for m in ("vf", "vf-exact", "hybrid", "ompl"):
        if name == "paper_task2_deep" and m in ("hybrid", "ompl"):
            continue
        r = make_planner(pb, m).plan(pb.start, pb.targets)
        h = hashlib.sha1(np.round(r.path, 9).tobytes()).hexdigest()[:10]
        print(f"{name:<24} {m:<9} {str(r.status):<10} it={r.iterations:<5} travel={r.travel_distance_m*1e3:.3f}mm "
              f"clr={r.min_clearance_m*1e3:.4f}mm path={h}")
