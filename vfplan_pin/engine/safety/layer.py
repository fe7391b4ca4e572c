"""The assembler: every member's rows stacked, the desired velocity projected on them by one small QP.

Each cycle, after the virtual-force step and before the command filter::

    qd = argmin_x  1/2 (x - qd*)^T W (x - qd*)   s.t.  G x <= h        (G, h: every member's rows)

``qd*`` is the VF step's joint velocity [rad/s].  When ``qd*`` already keeps every
row it is returned as it is (its own projection; no QP is solved).  The weight W:

* ``"identity"``: the least change of joint speeds, every joint alike;
* ``"inertia"``: the arm's joint-space inertia M(q) (Pinocchio's CRBA), the least
  change of kinetic energy: Gauss's principle of least constraint, the correction a
  set of contact impulses ``G^T lambda = M (x - qd*)`` would make on the links, the
  same metric in which eq (15) turns the virtual forces into motion.  It moves
  light distal joints before heavy proximal ones, for the same effect at a witness point.

When the QP has no solution the layer falls back, and counts each step:

1. a row the joints cannot meet on their own within their speed limits has been relaxed by its
   member already (the dampers: :func:`~vfplan_pin.engine.safety.rows.damper_rows`);
2. if the QP is infeasible (:attr:`SafetyStats.infeasible`: dampers that together ask for
   more than the arm can do, e.g. an obstacle sweeping past links that cannot all flee), the
   rows of the *soft* members (the dampers; joint limits stay hard) get a slack each,
   ``G_r x <= h_r + s_r``, ``s_r >= 0``, paid ``SOFT_WEIGHT w_r s_r^2``: the arm does the least
   violation it can, fleeing as far as it can from every row at once, where ``w_r`` is the row's
   member's ``row_priority()`` (the dampers: 1 for a moving obstacle or another arm,
   :data:`~vfplan_pin.engine.safety.dampers.CONTROLLED_PRIORITY` for the static scene and the arm
   itself, so the arm is not driven into the bench to escape a box)
   (:attr:`SafetyStats.softened`; needs the layer's ``soft_solver``);
3. without a soft solver, or should it fail, the QP is solved with every soft row's ``h``
   clipped at 0, "do not approach anything any further", which ``x = 0`` satisfies
   (:attr:`SafetyStats.relaxed`);
4. should the solver still fail, ``qd*`` is scaled down to the largest fraction that keeps
   those clipped rows (HaltGuard's scaling, exact here: the rows are linear in the
   fraction; :attr:`SafetyStats.scaled`, and :attr:`SafetyStats.stopped` when that is 0).

The QP solver is the caller's (:class:`QPSolver`, an adapter: the core imports none;
see :mod:`vfplan_pin.adapters.qp`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin

from vfplan_pin._jit import njit
from vfplan_pin.engine.safety.base import Constraint, SafetyCycle, SafetyLimit
from vfplan_pin.errors import ConfigError

__all__ = ["QPSolver", "SafetyLayer", "SafetyStats", "SafetyCost", "WEIGHTS"]

#: The projection's weights (see the module docstring).
WEIGHTS = ("identity", "inertia")
#: Feasibility tolerance of a row [m/s or rad/s].
ROW_TOLERANCE = 1e-7
#: Weight of a soft row's squared violation [(m/s)^-2], against the weight's own scale (step 2).
SOFT_WEIGHT = 1e3


class QPSolver(Protocol):
    """A dense QP solver: the minimiser of ``1/2 x^T H x + g^T x`` subject to ``G x <= h``.

    ``H`` is positive definite; the solver returns ``None`` when there is no feasible point.
    """

    name: str

    def solve(self, H: np.ndarray, g: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        """The minimiser [rad/s], or ``None`` when the rows have no feasible point."""


@dataclass
class SafetyStats:
    """Counts over a run (cycles).

    Attributes:
        cycles: Cycles projected.
        constrained: Cycles where ``qd*`` broke a row and the QP changed it.
        infeasible: Cycles where the QP had no solution.
        softened: Of those, cycles solved with the soft rows' violation paid for (step 2).
        relaxed: Of those, cycles solved with every soft row clipped at 0 (step 3).
        scaled, stopped: Cycles that fell back to scaling ``qd*`` (step 3), and those scaled to 0.
        rows: Rows per member, summed over cycles.
        max_rows: The most rows in one cycle.
    """

    cycles: int = 0
    constrained: int = 0
    infeasible: int = 0
    softened: int = 0
    relaxed: int = 0
    scaled: int = 0
    stopped: int = 0
    rows: dict[str, int] = field(default_factory=dict)
    max_rows: int = 0

    def as_dict(self) -> dict:
        """The counts as a JSON-safe mapping (``metrics.json``)."""
        return {"cycles": self.cycles, "constrained": self.constrained, "infeasible": self.infeasible,
                "softened": self.softened, "relaxed": self.relaxed, "scaled": self.scaled, "stopped": self.stopped,
"rows": dict(self.rows), "max_rows": self.max_rows}


@dataclass
class SafetyCost:
    """Wall time of the layer's parts in the last cycle [s]."""

    kinematics: float = 0.0
    rows: float = 0.0
    qp: float = 0.0

    @property
    def total(self) -> float:
        """The three parts summed [s]."""
        return self.kinematics + self.rows + self.qp


class SafetyLayer:
    """Stacks the members' rows and projects the desired joint velocity on them (see the module docstring).

    Build, then solve: :meth:`update` (the arm's state), :meth:`build` (the rows, to inspect),
    :meth:`project` (the QP); :meth:`step` does all three.

    Args:
        cycle: The arm's cycle (its limits and latency).
        members: The constraint family's members (dampers, joint limits).
        solver: The QP solver (an adapter's, :mod:`vfplan_pin.adapters.qp`).
        soft_solver: A second solver of the same kind for the soft QP of step 2 (its variables are the
            joint velocities and the slacks; ``None``: no step 2).
        weight: ``"identity"`` or ``"inertia"`` (see :data:`WEIGHTS`).
    """

    def __init__(self, cycle: SafetyCycle, members: Sequence[SafetyLimit], solver: QPSolver, *,
                 soft_solver: QPSolver | None = None, weight: str = "identity"):
        if weight not in WEIGHTS:
            raise ConfigError("SafetyLayer.weight", f"one of {', '.join(WEIGHTS)}", weight)
        self.cycle = cycle
        self.members = list(members)
        #: per member: itself, whether its rows are soft, whether it weighs them (``row_priority``)
        self._member_kinds = [(m, bool(getattr(m, "soft", False)), hasattr(m, "row_priority")) for m in self.members]
        self.solver = solver
        self.soft_solver = soft_solver
        self.weight = weight
        self._soft_capacity = 16
        #: which rows of the last :meth:`build` are soft (their members': ``soft = True``)
        self.last_soft = np.zeros(0, dtype=bool)
        #: each row's weight in the soft QP (a member's ``row_priority()``, 1 without)
        self.last_priority = np.zeros(0)
        self.stats = SafetyStats(rows={m.name: 0 for m in self.members})
        self.cost = SafetyCost()
        self._mdata = cycle.model.createData()
        nv = cycle.model.nv
        self._eye = np.eye(nv)
        #: the last cycle's stacked rows (:meth:`build`) and projection
        self.last = Constraint.empty(nv)
        self.last_qd = np.zeros(nv)

    def update(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, t: float = 0.0) -> None:
        """The arm's commanded state (position [rad], velocity [rad/s], acceleration [rad/s^2]) at time t [s]."""
        t0 = time.perf_counter()
        self.cycle.update(q, qd, qdd, t)
        self.cost.kinematics = time.perf_counter() - t0

    def build(self) -> Constraint:
        """Every member's rows for this cycle, stacked."""
        t0 = time.perf_counter()
        cyc = self.cycle
        dt = cyc.period
        Gs, hs, spans = [], [], []
        rows = self.stats.rows
        m_rows = 0
        for m, soft_m, prio_m in self._member_kinds:
            c = m.compute_qp_inequalities(cyc, dt)
            k = len(c.h)
            if k:
                Gs.append(c.G)
                hs.append(c.h)
                if soft_m or prio_m:
                    spans.append((m_rows, m_rows + k, soft_m, m.row_priority() if prio_m else None))  # type: ignore[attr-defined]
                m_rows += k
                rows[m.name] = rows.get(m.name, 0) + k
        nv = cyc.model.nv
        self.last = Constraint(np.concatenate(Gs), np.concatenate(hs)) if Gs else Constraint.empty(nv)
        soft = np.zeros(m_rows, dtype=bool)  # each row's member's ``soft``, and its row_priority() (1 without)
        prio = np.ones(m_rows)
        for a, b, soft_m, p in spans:
            if soft_m:
                soft[a:b] = True
            if p is not None:
                prio[a:b] = p
        self.last_soft = soft
        self.last_priority = prio
        self.cost.rows = time.perf_counter() - t0
        return self.last

    def project(self, qd_star: np.ndarray, rows: Constraint | None = None,
                soft: np.ndarray | None = None) -> np.ndarray:
        """The joint velocity [rad/s] nearest ``qd_star`` (in the weight's metric) that keeps every row.

        ``rows`` and ``soft`` (which rows may be violated when they conflict): default the last
        :meth:`build`'s.
        """
        t0 = time.perf_counter()
        st = self.stats
        st.cycles += 1
        G, h = rows if rows is not None else self.last
        if soft is None:
            soft = self.last_soft if rows is None else np.zeros(len(h), dtype=bool)
        prio = self.last_priority if rows is None else np.ones(len(h))
        st.max_rows = max(st.max_rows, len(h))
        qd_star = np.asarray(qd_star, float)
        vlim = self.cycle.vlim
        if len(h) == 0 or _violation(G, h, qd_star) <= ROW_TOLERANCE:
            out = qd_star.copy()
        else:
            st.constrained += 1
            H = self._weight()
            g = -(H @ qd_star)
            x = self._solve(H, g, G, h)
            if x is None:
                st.infeasible += 1
                x = self._soften(H, g, G, h, soft, prio)
                if x is not None:
                    st.softened += 1
                else:
                    h0 = np.where(soft, np.maximum(h, 0.0), h)
                    x = self._solve(H, g, G, h0)
                    if x is not None:
                        st.relaxed += 1
                    else:
                        st.scaled += 1
                        x = self._scaled(qd_star, G, h0)
                        if not np.any(x):
                            st.stopped += 1
            out = np.clip(x, -vlim, vlim)
        self.last_qd = out
        self.cost.qp = time.perf_counter() - t0
        return out

    def warm_up(self, q: np.ndarray) -> None:
        """Do now, and forget, everything a first cycle would do for the first time.

        The kernels compiled (or loaded from numba's cache), the solvers' workspaces set up, the soft
        QP and the fallbacks run once, at ``q`` [rad] at rest.  The statistics, the costs and the
        members' distance bounds are reset.
        """
        nv = self.cycle.model.nv
        zero = np.zeros(nv)
        self.step(q, zero, zero, 0.0, zero)
        e = np.zeros((2, nv))
        e[0, 0], e[1, 0] = 1.0, -1.0
        conflict = Constraint(e, np.array([-1.0, -1.0]))  # x0 <= -1 and x0 >= 1: infeasible, softened
        self.project(np.full(nv, 0.1), conflict, np.array([True, True]))
        self.project(np.full(nv, 0.1), Constraint(e[:1], np.array([0.05])))  # a QP with a solution
        _violation(e, np.zeros(2), zero, 1e-6)
        self._scaled(zero, e, np.zeros(2))
        for m in self.members:
            warm = getattr(m, "warm_up", None)
            if warm is not None:
                warm(self.cycle)
            reset = getattr(m, "reset", None)
            if reset is not None:
                reset()
        self.stats = SafetyStats(rows={m.name: 0 for m in self.members})
        self.cost = SafetyCost()

    def step(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, t: float, qd_star: np.ndarray) -> np.ndarray:
        """:meth:`update`, :meth:`build` and :meth:`project` of one cycle."""
        self.update(q, qd, qdd, t)
        self.build()
        return self.project(qd_star)

    @staticmethod
    def _scaled(qd_star: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The largest fraction in [0, 1] of ``qd_star`` that keeps ``G x <= h`` (0 when none does), times it."""
        rate = G @ qd_star
        pos = rate > 0.0
        f = float(min(1.0, np.min(h[pos] / rate[pos]))) if pos.any() else 1.0
        if np.any(h < -ROW_TOLERANCE):  # a row that even x = 0 breaks: no fraction keeps it
            f = 0.0
        return max(f, 0.0) * qd_star

    def _soften(self, H: np.ndarray, g: np.ndarray, G: np.ndarray, h: np.ndarray,
                soft: np.ndarray, priority: np.ndarray | None = None) -> np.ndarray | None:
        """Step 2: the least violation of the soft rows, within the hard ones (``None``: no soft solver, or none).

        Each soft row's squared violation is weighted by its ``priority`` (default 1; the dampers'
        :meth:`row_priority`).
        """
        solver = self.soft_solver
        ms = int(soft.sum())
        if solver is None or ms == 0:
            return None
        while self._soft_capacity < ms:
            self._soft_capacity *= 2
        nv, k = len(g), self._soft_capacity
        w = np.ones(len(h)) if priority is None else priority
        Hz, gz, Gz, hz = _soft_qp(H, g, G, h, soft, w, k, SOFT_WEIGHT * float(np.trace(H)) / nv)
        hard = ~soft
        mh = len(h) - ms
        z = solver.solve(Hz, gz, Gz, hz)
        if z is None or not np.all(np.isfinite(z)):
            return None
        x = np.asarray(z[:nv], float)
        if mh and _violation(G[hard], h[hard], x, 1e-6) > 0.0:
            return None
        return x

    def _weight(self) -> np.ndarray:
        if self.weight == "identity":
            return self._eye
        M = pin.crba(self.cycle.model, self._mdata, self.cycle.q)
        return np.triu(M) + np.triu(M, 1).T

    def _solve(self, H: np.ndarray, g: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        x = self.solver.solve(H, g, G, h)
        if x is None or not np.all(np.isfinite(x)):
            return None
        x = np.asarray(x, float)
        if _violation(G, h, x, 1e-6) > 0.0:  # the solver's own tolerance, checked
            return None
        return x


@njit
def _soft_qp(H, g, G, h, soft, priority, k, scale):
    """The soft QP of step 2 over ``(x, s)``, ``k`` slacks (the first ``ms`` for the soft rows, in order).

    ``min 1/2 x^T H x + g^T x + 1/2 sum_r scale priority_r s_r^2`` subject to the hard rows, ``G_r x - s_r
    <= h_r`` for the soft ones and ``s >= 0``: rows hard, then soft, then ``-s <= 0``.
    """
    nv = g.shape[0]
    m = h.shape[0]
    ms = 0
    for r in range(m):
        if soft[r]:
            ms += 1
    mh = m - ms
    n = nv + k
    Hz = np.zeros((n, n))
    Hz[:nv, :nv] = H
    gz = np.zeros(n)
    gz[:nv] = g
    for j in range(k):
        Hz[nv + j, nv + j] = scale
    rows = mh + ms + k
    Gz = np.zeros((rows, n))
    hz = np.zeros(rows)
    a = 0
    b = 0
    for r in range(m):
        if soft[r]:
            i = mh + b
            Hz[nv + b, nv + b] = scale * priority[r]
            Gz[i, nv + b] = -1.0
            b += 1
        else:
            i = a
            a += 1
        for c in range(nv):
            Gz[i, c] = G[r, c]
        hz[i] = h[r]
    for j in range(k):
        Gz[mh + ms + j, nv + j] = -1.0
    return Hz, gz, Gz, hz


@njit
def _violation(G, h, x, rel=0.0):
    """The largest ``G_r x - h_r - rel (1 + |h_r|)`` over the rows (-inf without rows)."""
    worst = -np.inf
    for r in range(G.shape[0]):
        s = -h[r] - rel * (1.0 + abs(h[r]))
        for i in range(G.shape[1]):
            s += G[r, i] * x[i]
        worst = max(worst, s)
    return worst
