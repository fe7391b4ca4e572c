"""PNG plots of one plan (matplotlib's Agg canvas: no display, no pyplot state).

* ``joint_angles.png``: joint angles [deg] against the iteration (the paper's Fig. 7),
  with the iterations where targets were reached;
* ``force_field.png``: |F_rep| against Cx for several Er, with this robot's Kf
  and each distinct Kp of its covers (the paper's Fig. 3, eq (12) with eq (24)'s
  zero outside D_max);
* ``clearance.png``: the exact (Coal) minimum clearance [mm] per step, and below it
  the field force on every carrier (ellipsoid, or link for ``vf-exact``);
* ``forces.png``: |F_att| and total |F_rep| [N] per iteration.

Output is deterministic: fixed figure sizes, dpi and style, and no ``Software``
or date metadata in the PNG.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from vfplan_pin.config import PlannerConfig
from vfplan_pin.engine.result import PlanResult
from vfplan_pin.forces.eq10_14_ellipsoid_field import repulsion_magnitude
from vfplan_pin.model.robot import Robot

__all__ = [
    "PLOT_FILES",
    "DEFAULT_ER_VALUES",
    "write_plots",
    "plot_pngs",
    "plot_joint_angles",
    "plot_force_field",
    "plot_clearance",
    "plot_forces",
]

#: Where a plot goes: a file path (written atomically) or a binary file object (e.g. ``io.BytesIO``).
PlotTarget = str | Path | BinaryIO
#: The files :func:`write_plots` writes, in order.
PLOT_FILES = ("joint_angles.png", "force_field.png", "clearance.png", "forces.png")
#: Er values of the force-field plot (the paper's Fig. 3 shows a family like it).
DEFAULT_ER_VALUES = (0.0, 0.1, 0.2, 0.5, 1.0)
DPI = 100
_RC = {
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "svg.hashsalt": "vfplan",
    "path.simplify": True,
}
# PNG metadata: no "Software" key (which would carry the matplotlib version) and no date
_METADATA: dict[str, str | None] = {"Software": None}


def _figure(w: float, h: float):
    """A fresh Agg figure of w x h inches, under the module's fixed style."""
    # the Agg canvas directly: no pyplot, no global backend switch, no display needed
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, target):
    """Save as PNG into ``target``: a path (written atomically) or a binary file object."""
    if not isinstance(target, (str, Path)):
        fig.savefig(target, format="png", dpi=DPI, metadata=_METADATA)
        return target
    path = Path(target)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png", dpi=DPI, metadata=_METADATA)
    tmp.replace(path)
    return path


def _style():
    import matplotlib

    return matplotlib.rc_context(_RC)


def _xmax(last: int) -> float:
    """The right end of an iteration axis: the last iteration and 1.5 % more, so a target line there shows."""
    return max(1.0, 1.015 * float(last))


def _mark_targets(ax, target_steps: Sequence[int], *, label: bool = True) -> None:
    """Dashed lines at the iterations where a target (or a hybrid waypoint) was reached; T1, T2, ... if few."""
    label_each = label and len(target_steps) <= 10
    for k, s in enumerate(target_steps):
        ax.axvline(s, color="tab:green", ls="--", lw=1.0, alpha=0.8,
                   label="target reached" if (label and k == 0) else None)
        if label_each:
            ax.annotate(f"T{k + 1}", (s, 1.0), xycoords=("data", "axes fraction"), xytext=(-3, -10),
                        textcoords="offset points", ha="right", color="tab:green", fontsize=8)


# ----------------------------------------------------------------------
def plot_joint_angles(path: PlotTarget, result: PlanResult, robot: Robot, timed=None, limits=None) -> PlotTarget:
    """Joint angles [deg] against the iteration, one line per joint (paper Fig. 7).

    With a timed trajectory (a :class:`~vfplan_pin.adapters.timing.trajectory.TimedTrajectory`) and its
    ``limits``, a second panel: each joint's timed velocity as a fraction of its limit against time [s],
    with the limits at +-1.
    """
    with _style():
        two = timed is not None and limits is not None and len(timed.t) > 1
        fig = _figure(8.0, 7.4 if two else 4.2)
        ax = fig.add_subplot(2, 1, 1) if two else fig.add_subplot()
        q = np.degrees(np.asarray(result.path, float))
        it = np.arange(len(q))
        nq = q.shape[1] if q.ndim == 2 else 0
        names = list(robot.joint_names) + [f"q{i}" for i in range(len(robot.joint_names), nq)]
        if q.ndim == 2 and len(q):
            for j in range(q.shape[1]):
                ax.plot(it, q[:, j], lw=1.6, label=names[j])
        _mark_targets(ax, result.target_steps)
        ax.set_xlabel("iteration")
        ax.set_ylabel("joint angle [deg]")
        ax.set_title(f"Joint angles ({robot.name}, {result.method}, {result.status})")
        ax.set_xlim(0, _xmax(len(q) - 1))
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
        if two:
            bx = fig.add_subplot(2, 1, 2)
            vmax = np.asarray(limits.velocity, float)
            frac = np.asarray(timed.qd, float) / vmax
            for j in range(frac.shape[1]):
                bx.plot(timed.t, frac[:, j], lw=1.3, label=f"{names[j]} ({vmax[j]:.2f} rad/s)")
            for y in (-1.0, 1.0):
                bx.axhline(y, color="black", ls="--", lw=1.0, label="limit" if y > 0 else None)
            bx.set_xlabel("time [s]")
            bx.set_ylabel("joint velocity / its limit")
            bx.set_title(f"Timed ({timed.method}, {timed.duration_s:.2f} s): velocity beside its limit")
            bx.set_xlim(0.0, max(float(timed.t[-1]), 1e-9))
            bx.set_ylim(-1.15, 1.15)
            bx.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False, fontsize=8)
        return _save(fig, path)


def distinct_kps(robot: Robot, decimals: int = 3) -> list[float]:
    """The distinct Kp of a robot's covers, rounded to ``decimals``, ascending."""
    return sorted({round(float(e.kp), decimals) for e in robot.ellipsoids})


def plot_force_field(path: PlotTarget, robot: Robot, config: PlannerConfig,
                     er_values: Sequence[float] = DEFAULT_ER_VALUES, result: PlanResult | None = None) -> PlotTarget:
    """|F_rep| against Cx for several Er, one panel per distinct Kp (paper Fig. 3).

    Uses :func:`~vfplan_pin.forces.eq10_14_ellipsoid_field.repulsion_magnitude` (eq (12), zero
    outside D_max, the Er -> 0 step).  Solid grey: D_min (Cx = Kp); dotted: each
    D_max (Cx = Kp + Er).
    """
    kf = float(config.field.k_f)
    eps = float(config.field.er_epsilon)
    kps = distinct_kps(robot) or [1.05]
    n = len(kps)
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    with _style():
        fig = _figure(4.0 * ncols + 0.6, 3.3 * nrows + 0.3)
        axes = fig.subplots(nrows, ncols, squeeze=False)
        cmap = _cmap("viridis")
        er_max = max(er_values) if er_values else 1.0
        for idx, kp in enumerate(kps):
            ax = axes[idx // ncols][idx % ncols]
            lo, hi = max(1.0, kp - 0.25), kp + er_max + 0.25
            cx = np.linspace(lo, hi, 1601)
            cx = np.union1d(cx, [kp, *(kp + e for e in er_values)])  # the steps exactly
            for k, er in enumerate(er_values):
                c = cmap(0.9 * k / max(1, len(er_values) - 1))
                f = np.array([repulsion_magnitude(float(x), kp, float(er), kf, eps) for x in cx])
                ax.plot(cx, f, color=c, lw=1.6, label=f"Er = {er:g}", drawstyle="default")
                if er > 0:
                    ax.axvline(kp + er, color=c, ls=":", lw=0.9)
            ax.axvline(kp, color="0.3", lw=1.2, label="D_min (Cx = Kp)")
            names = [e.name for e in robot.ellipsoids if round(float(e.kp), 3) == kp]
            ax.set_title(f"Kp = {kp:g}  ({', '.join(names)})", fontsize=9)
            ax.set_xlabel("Cx = (|R1| + |R2|) / |L|")
            ax.set_ylabel("|F_rep| [N]")
            ax.set_xlim(lo, hi)
            ax.set_ylim(-0.03 * kf, 1.05 * kf)
            if idx == 0:
                ax.legend(loc="upper right", frameon=True)
        for idx in range(n, nrows * ncols):
            axes[idx // ncols][idx % ncols].set_visible(False)
        sub = f"Kf = {kf:g} N, {robot.name}"
        if result is not None and len(result.er):
            sub += f"; Er in this run: 0 .. {float(np.max(result.er)):.2f}"
        fig.suptitle(f"3D-F2 force field, eq (12): {sub}; dotted: D_max (Cx = Kp + Er)", fontsize=10)
        return _save(fig, path)


def _cmap(name: str):
    import matplotlib

    return matplotlib.colormaps[name]


def _carrier_forces(result: PlanResult) -> tuple[np.ndarray, list[str]]:
    f = np.asarray(result.ellipsoid_force_n, float)
    if f.ndim != 2:
        f = np.zeros((0, 0))
    names = list(result.carrier_names) or [f"carrier {i}" for i in range(f.shape[1])]
    names = names[: f.shape[1]] + [f"carrier {i}" for i in range(len(names), f.shape[1])]
    return f, names


def plot_clearance(path: PlotTarget, result: PlanResult, dt: float | None = None) -> PlotTarget:
    """Exact minimum clearance [mm] per step; below it, |F_rep| on each carrier per iteration."""
    clr = np.asarray(result.clearance_m, float) * 1e3
    f, names = _carrier_forces(result)
    nc = max(1, f.shape[1])
    with _style():
        fig = _figure(8.0, 4.0 + 0.32 * nc)
        ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[3.0, 0.6 + 0.35 * nc])
        it = np.arange(len(clr))
        if len(clr):
            body = np.asarray(result.body_clearance_m, float) * 1e3
            if body.ndim == 2 and body.shape[0] == len(clr) and body.shape[1] == len(result.body_names):
                # thin lines: the bodies that are the closest one at some step
                closest = np.unique(np.argmin(np.where(np.isfinite(body), body, np.inf), axis=1))
                for j in closest:
                    ax.plot(it, body[:, j], lw=0.9, alpha=0.6, ls="-", label=f"{result.body_names[j]}")
            ax.plot(it, clr, color="tab:blue", lw=1.8, label="min clearance (exact, Coal)")
            k = int(np.argmin(clr))
            ax.plot([k], [clr[k]], "o", color="tab:red", ms=5, label=f"minimum {clr[k]:.1f} mm at step {k}")
            ax.axhline(0.0, color="tab:red", lw=1.0)
            top = float(np.percentile(clr, 98)) if len(clr) > 5 else float(np.max(clr))
            ax.set_ylim(min(-2.0, float(np.min(clr)) * 1.1), max(top * 1.08, 10.0))
        _mark_targets(ax, result.target_steps)
        ax.set_ylabel("clearance [mm]")
        t = f"Minimum robot-obstacle clearance ({result.method}, {result.status})"
        if dt:
            t += f"; dt = {dt:g} s per iteration"
        ax.set_title(t)
        ax.legend(loc="lower left")
        if f.size:
            vmax = max(float(np.max(f)), 1e-9)
            # one row per carrier, iteration i covers [i, i + 1) (the force acting on step i -> i + 1)
            im = ax2.imshow(f.T, aspect="auto", interpolation="nearest", cmap=_cmap("Reds"), vmin=0.0, vmax=vmax,
                            extent=(0, f.shape[0], nc - 0.5, -0.5))
            ax2.set_yticks(range(nc), [f"{nm} ({int(np.sum(row > 0))})" for nm, row in zip(names, f.T)])
            cb = fig.colorbar(im, ax=ax2, pad=0.01, fraction=0.04)
            cb.set_label("|F_rep| [N]")
            ax2.grid(False)
        else:
            ax2.text(0.5, 0.5, "no field data for this method", ha="center", va="center", transform=ax2.transAxes)
            ax2.set_yticks([])
        ax2.set_xlabel("iteration")
        ax2.set_title("field force per carrier (in brackets: active iterations)", fontsize=9)
        ax2.set_xlim(0, _xmax(len(clr) - 1))
        return _save(fig, path)


def plot_forces(path: PlotTarget, result: PlanResult) -> PlotTarget:
    """|F_att| and total |F_rep| [N] against the iteration."""
    att = np.asarray(result.attraction_n, float)
    rep = np.asarray(result.repulsion_n, float)
    with _style():
        fig = _figure(8.0, 3.8)
        ax = fig.add_subplot()
        if len(att):
            ax.plot(np.arange(len(att)), att, color="tab:green", lw=1.6, label="|F_att| (end-effector)")
        if len(rep):
            ax.plot(np.arange(len(rep)), rep, color="tab:red", lw=1.4, label="|F_rep| (sum over carriers)")
        _mark_targets(ax, result.target_steps, label=False)
        ax.set_xlabel("iteration")
        ax.set_ylabel("force [N]")
        ax.set_title(f"Attractive and repulsive forces ({result.method})")
        ax.set_xlim(0, _xmax(max(len(att), len(rep), *result.target_steps, 1)))
        top = max([1.0] + [float(np.max(a)) for a in (att, rep) if len(a)])
        ax.set_ylim(0.0, 1.15 * top)
        ax.legend(loc="center left")
        return _save(fig, path)


def plot_pngs(result: PlanResult, robot: Robot, config: PlannerConfig,
              er_values: Sequence[float] = DEFAULT_ER_VALUES, timed=None, limits=None) -> dict[str, bytes]:
    """The four PNGs in memory, ``{file name: PNG bytes}`` in :data:`PLOT_FILES` order.

    ``timed`` and ``limits``: see :func:`plot_joint_angles`.

    For an atomic result folder: ``write_result_dir(out, {**files, **plot_pngs(...)})``.
    """
    bufs = {name: io.BytesIO() for name in PLOT_FILES}
    plot_joint_angles(bufs[PLOT_FILES[0]], result, robot, timed, limits)
    plot_force_field(bufs[PLOT_FILES[1]], robot, config, er_values, result)
    plot_clearance(bufs[PLOT_FILES[2]], result, config.dynamics.dt)
    plot_forces(bufs[PLOT_FILES[3]], result)
    return {name: b.getvalue() for name, b in bufs.items()}


def write_plots(out_dir: Path, result: PlanResult, robot: Robot, config: PlannerConfig,
                er_values: Sequence[float] = DEFAULT_ER_VALUES) -> list[Path]:
    """Write the four PNGs (:data:`PLOT_FILES`) into ``out_dir``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in PLOT_FILES]
    plot_joint_angles(paths[0], result, robot)
    plot_force_field(paths[1], robot, config, er_values, result)
    plot_clearance(paths[2], result, config.dynamics.dt)
    plot_forces(paths[3], result)
    return paths
