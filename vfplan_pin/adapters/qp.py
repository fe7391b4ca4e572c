"""The safety layer's QP solvers: proxsuite's dense ProxQP and DAQP, each set up once and warm-started.

The layer (:class:`~vfplan_pin.engine.safety.layer.SafetyLayer`) solves one small
dense QP per constrained cycle::

    min_x  1/2 x^T H x + g^T x   s.t.  G x <= h        (x: nv joint velocities; G: a few dozen rows)

Both solvers keep their workspace between cycles.  The number of rows changes
from cycle to cycle while a workspace has a fixed size, so the rows are padded
to a capacity with empty rows (``0 x <= +inf``) and the workspace is rebuilt,
larger, only when a cycle has more rows than it holds (or another number of
variables: the layer's soft QP has the slacks too, and keeps a solver of its own).

* :class:`ProxsuiteSolver`: ``proxsuite.proxqp.dense.QP``, ``init`` once, then
  ``update`` and ``solve`` each cycle, warm-started from the previous result
  (``InitialGuess.WARM_START_WITH_PREVIOUS_RESULT``).  After a cycle without a
  solution it is set up again, cold: a warm start from an infeasible problem's
  iterate failed on most of the feasible cycles that followed (92 of 158 solved on
  recorded Panda cycles, against 158 cold).
* :class:`DaqpSolver`: ``daqp.Model``, ``setup`` once, then ``update`` and
  ``solve``; a dual active-set method that starts from the previous active set.

``python -m benchmarks qp`` times both on recorded cycles of the same runs (the
default is the faster; :data:`SOLVERS` names both).  Both return ``None``
when the QP has no solution.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vfplan_pin.errors import ConfigError

__all__ = ["ProxsuiteSolver", "DaqpSolver", "SOLVERS", "DEFAULT_SOLVER", "make_qp_solver"]

#: "+inf" of a padded row.
_INF = 1e20


class _Padded:
    """Rows padded to a capacity that grows by doubling."""

    name = "padded"

    def __init__(self, nv: int, capacity: int = 32):
        if nv <= 0:
            raise ConfigError(f"{type(self).__name__}.nv", "a number of variables > 0", nv)
        self.nv = int(nv)
        self.capacity = max(int(capacity), 1)
        self._C = np.zeros((self.capacity, self.nv))
        self._u = np.full(self.capacity, _INF)
        self._l = np.full(self.capacity, -_INF)
        self._ready = False
        #: solves and rebuilds of the workspace (for the benchmark)
        self.solves = 0
        self.rebuilds = 0

    def _fill(self, G: np.ndarray, h: np.ndarray) -> None:
        m = len(h)
        if G.shape[1] != self.nv:  # another number of variables: a new workspace
            self.nv = int(G.shape[1])
            self._C = np.zeros((self.capacity, self.nv))
            self._ready = False
        if m > self.capacity:
            cap = self.capacity
            while cap < m:
                cap *= 2
            self.capacity = cap
            self._C = np.zeros((cap, self.nv))
            self._u = np.full(cap, _INF)
            self._l = np.full(cap, -_INF)
            self._ready = False
        C, u = self._C, self._u
        C[:m] = G
        C[m:] = 0.0
        u[:m] = h
        u[m:] = _INF


class ProxsuiteSolver(_Padded):
    """proxsuite's dense ProxQP, warm-started (see the module docstring).

    Args:
        nv: Number of variables.
        capacity: Rows the workspace holds at first (it grows when needed).
        eps_abs: Absolute accuracy [units of the rows].
        max_iter: Iterations before giving up (an infeasible QP runs to it: ProxQP's infeasibility
            detection needs them).
    """

    name = "proxsuite"

    def __init__(self, nv: int, capacity: int = 32, eps_abs: float = 1e-7, max_iter: int = 1000):
        import proxsuite

        self._proxqp = proxsuite.proxqp
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        super().__init__(nv, capacity)
        self._qp: Any = None
        self._warm = False

    def _build(self, H: np.ndarray, g: np.ndarray) -> None:
        px = self._proxqp
        qp = px.dense.QP(self.nv, 0, self.capacity)
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.primal_infeasibility_solving = False
        qp.settings.verbose = False
        qp.init(H, g, np.zeros((0, self.nv)), np.zeros(0), self._C, self._l, self._u)
        self._qp = qp
        self._warm = False
        self._ready = True
        self.rebuilds += 1

    def solve(self, H: np.ndarray, g: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        """See :meth:`~vfplan_pin.engine.safety.layer.QPSolver.solve` (proxsuite, warm-started after the first)."""
        self._fill(G, h)
        if not self._ready or self._qp is None:
            self._build(H, g)
        else:
            self._qp.update(H=H, g=g, C=self._C, l=self._l, u=self._u)
        qp = self._qp
        qp.solve()
        if not self._warm:  # warm starts from a previous result once there is one (before that it crashes)
            qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._warm = True
        self.solves += 1
        if qp.results.info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            self._ready = False  # start the next cycle cold
            return None
        return np.array(qp.results.x)


class DaqpSolver(_Padded):
    """DAQP's dual active-set solver, its workspace kept and warm-started (see the module docstring).

    Args:
        nv: Number of variables.
        capacity: Rows the workspace holds at first (it grows when needed).
    """

    name = "daqp"

    def __init__(self, nv: int, capacity: int = 32):
        import daqp

        self._daqp = daqp
        super().__init__(nv, capacity)
        self._model: Any = None

    def _build(self, H: np.ndarray, g: np.ndarray) -> None:
        model = self._daqp.Model()
        flag, _ = model.setup(H, g, self._C, self._u, self._l)
        if flag < 0:
            raise ConfigError("DaqpSolver", "a positive definite H (DAQP's setup)", flag)
        self._model = model
        self._ready = True
        self.rebuilds += 1

    def solve(self, H: np.ndarray, g: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
        """See :meth:`~vfplan_pin.engine.safety.layer.QPSolver.solve` (DAQP; ``None`` unless optimal)."""
        self._fill(G, h)
        if not self._ready or self._model is None:
            self._build(H, g)
        else:
            self._model.update(H=H, f=g, A=self._C, bupper=self._u, blower=self._l)
        x, _, flag, _ = self._model.solve()
        self.solves += 1
        if flag < 1:  # 1: optimal; negative: infeasible, cycling, iteration limit, ...
            return None
        return np.array(x)


#: The solvers by name.
SOLVERS = {"proxsuite": ProxsuiteSolver, "daqp": DaqpSolver}
#: The default (the faster on the recorded cycles, ``python -m benchmarks qp``).
DEFAULT_SOLVER = "daqp"


def make_qp_solver(name: str, nv: int) -> ProxsuiteSolver | DaqpSolver:
    """The solver ``name`` (one of :data:`SOLVERS`) for ``nv`` variables.

    Raises:
        ConfigError: an unknown name.
    """
    cls = SOLVERS.get(name)
    if cls is None:
        raise ConfigError("qp solver", f"one of {', '.join(SOLVERS)}", name)
    return cls(nv)
