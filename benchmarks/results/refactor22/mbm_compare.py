"""Compare two `vfplan bench mbm` results.json run by run: outcomes only (status, success, lengths), not times."""
import json
import sys

KEYS = ("status", "success", "collision_free", "at_goal", "iterations", "joint_length_rad")


def same(x, y) -> bool:
    return all(abs(x[q] - y[q]) < 1e-9 if isinstance(x.get(q), float) else x.get(q) == y.get(q) for q in KEYS)


a = json.load(open(sys.argv[1]))
b = json.load(open(sys.argv[2]))
pa = {(p["family"], p["index"]): p for p in a["records"]}
pb = {(p["family"], p["index"]): p for p in b["records"]}
assert pa.keys() == pb.keys()
n_same = n_diff = 0
for k in sorted(pa):
    ra, rb = pa[k].get("runs", {}), pb[k].get("runs", {})
    for m in ra:
        if same(ra[m], rb[m]):
            n_same += 1
        else:
            n_diff += 1
            print("DIFF", k, m, {q: (ra[m].get(q), rb[m].get(q)) for q in KEYS})
print(f"{n_same} runs identical in outcome, {n_diff} differ")
