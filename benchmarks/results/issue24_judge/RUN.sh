#!/bin/sh
# Issue 24, the exact judge and batched certification (branch judge): before (main, as a source tree of
# its own, imported first through PYTHONPATH; python -P so the working directory does not come first)
# and after (this branch), MotionBenchMaker, 3 families x 5 problems per robot, methods ompl, plain,
# hybrid. Each run prints its own paired ratios; runs alternate main / branch per robot, twice.
# Timing: under the machine-wide lock. Run from the repository root of the branch.
set -e
OUT=benchmarks/results/issue24_judge
MAIN_SRC=${MAIN_SRC:-/tmp/judge/main-src}   # git archive <main commit> | tar -x -C "$MAIN_SRC"
DATA=${VFPLAN_MBM_DATA:-../shared/data/motionbenchmaker}
DATA=$(cd "$DATA" && pwd)
FAMS=bookshelf_small,box,table_pick
git -C "$MAIN_SRC" rev-parse HEAD 2>/dev/null || cat "$MAIN_SRC/.commit" 2>/dev/null || true
# 1. validity cost per state, exact (contacts) against the query without contacts, same run
flock /tmp/vfplan-bench.lock .venv/bin/python benchmarks/collision.py --families bookshelf_small,cage \
    --problems 2 --states 300 --repeats 5 > "$OUT/collision_exact_cost.txt"
# 2. warm-up (numba caches of both trees; not kept)
for src in main branch; do
    pp=$([ "$src" = main ] && echo "$MAIN_SRC" || echo "$PWD")
    PYTHONPATH="$pp" .venv/bin/python -P -c "from vfplan_pin.cli import console_main; console_main()" bench mbm \
        --robot ur5 --families box --limit 1 --methods ompl,hybrid --data "$DATA" --out "/tmp/judge/warm_$src" --quiet
done
# 3. the bench, main then branch, per robot
for round in 1 2; do
for robot in panda ur5; do
    for src in main branch; do
        pp=$([ "$src" = main ] && echo "$MAIN_SRC" || echo "$PWD")
        PYTHONPATH="$pp" .venv/bin/python -P -c "import vfplan_pin, sys; sys.stderr.write(vfplan_pin.__file__ + '\\n')"
        flock /tmp/vfplan-bench.lock env PYTHONPATH="$pp" .venv/bin/python -P -c \
            "from vfplan_pin.cli import console_main; console_main()" bench mbm --robot "$robot" --families "$FAMS" \
            --limit 5 --methods ompl,plain,hybrid --data "$DATA" --out "$OUT/mbm_${src}_${robot}_$round" --quiet
    done
done
done
# 4. the paired ratios of every run, from its results.json (main's report does not print them)
.venv/bin/python - "$OUT" <<'PY'
import json, sys
from pathlib import Path
from vfplan_pin.bench.mbm.report import _coal_share, _paired
out = Path(sys.argv[1])
lines = []
for run in sorted(out.glob("mbm_*_*_*/results.json")):
        src, robot, rnd = run.parent.name.split("_")[1:]
        d = json.loads(run.read_text())
        valid = [r for r in d["records"] if r["valid"]]
        fams = list(d["families"])
        p = _paired(valid, d["methods"], fams)
        for key, per in p.items():
            lines.append(f"{robot} {src:<6} round {rnd} {key:<16} " + "  ".join(
                f"{f} {v['ratio']:.2f}x ({v['problems']})" if v["ratio"] else f"{f} -" for f, v in per.items()))
        for m, per in _coal_share(valid, d["methods"], fams).items():
            lines.append(f"{robot} {src:<6} round {rnd} coal share {m:<6} " + "  ".join(
                f"{f} {v['share'] * 100:.1f} % of {v['states']}" for f, v in per.items() if v["share"] is not None))
(out / "paired.txt").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
# 5. the sphere filter against the exact judge again, mbm_ur5 (not timing): 0 disagreements and 0 Coal
#    false negatives on the 100,000 states where main's judge had 1
.venv/bin/python benchmarks/fast_validity_equivalence.py --robots mbm_ur5 \
    --out "$OUT/fast_validity_equivalence_mbm_ur5.txt"
