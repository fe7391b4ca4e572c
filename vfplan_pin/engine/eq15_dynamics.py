"""The virtual joints' spring-damper dynamics, eq (15) of the paper.

    tau = I qdd + beta qd + k_sp (q - q_rest)                    (15)

``tau`` holds the virtual-force torques of eq (21).  Two modes:

* ``paper``: I is the diagonal of :class:`~vfplan_pin.config.DynamicsParams`.
* ``rigid_body``: I is Pinocchio's joint-space inertia M(q) (CRBA), scaled by
  one constant ``s = trace(I_paper) / trace(M(q_start))``; there is no gravity
  (the virtual arm floats; gravity is the real controller's job).  The scale
  keeps the paper's force constants meaningful: a real arm's M(q) is ~100x
  smaller than the paper's I = [200 ... 1], and unscaled it turned the arm into
  a first-order system that chattered +-2 cm around the target of Task 1
  without ever settling within 5 mm.  M(q)'s shape (coupling, and how it
  changes with q) is kept; only its units are rescaled.

**Integration.**  With the paper's dt = 0.1 s and I6 = 1, explicit Euler is
unstable once beta > 2 I6 / dt = 20.  We integrate the linear spring-damper
part implicitly (backward Euler on q and qd, with tau held over the step):

    (I + dt beta + dt^2 k_sp) qd+ = I qd + dt (tau - k_sp (q - q_rest))
    q+ = q + dt qd+

For symmetric positive definite I, beta >= 0, k_sp >= 0 the update matrix has
spectral radius below 1 for any dt, so any beta >= 0 is stable.

**Rest position.**  The paper's joints "spring back to [their] initial
position": ``q_rest`` is the start configuration.

**Joint limits** (not in the paper): after each step q is clamped to the URDF
limits and the velocity of a clamped joint is set to zero.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from vfplan_pin.config import DynamicsParams

__all__ = ["SpringDamperDynamics"]


class SpringDamperDynamics:
    """Implicit integrator of eq (15) for one robot.

    Args:
        model: Pinocchio model (``rigid_body`` mode uses its CRBA).
        params: Mode, dt, I, k_sp, beta.
        q_rest: Spring rest configuration [rad].
        lower, upper: Joint limits [rad].
    """

    def __init__(self, model: pin.Model, params: DynamicsParams, q_rest: np.ndarray,
                 lower: np.ndarray, upper: np.ndarray):
        n = model.nv
        self.model = model
        self.data = model.createData()
        self.params = params
        self.dt = float(params.dt)
        self.inertia = np.array(params.inertia_vector(n), dtype=float)
        self.stiffness = np.array(params.stiffness_vector(n), dtype=float)
        self.damping = np.array(params.damping_vector(n), dtype=float)
        for name, v in (("inertia", self.inertia), ("stiffness", self.stiffness), ("damping", self.damping)):
            if v.shape != (n,):
                raise ValueError(f"DynamicsParams.{name}: expected {n} values, got {v.size}")
        if params.mode == "paper" and not np.all(self.inertia > 0):
            raise ValueError("DynamicsParams.inertia: expected values > 0 in paper mode")
        self.q_rest = np.array(q_rest, dtype=float)
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        dt = self.dt
        self._lhs_diag = self.inertia + dt * self.damping + dt * dt * self.stiffness
        self._extra_diag = dt * self.damping + dt * dt * self.stiffness
        self.inertia_scale = 1.0
        self._symmetrise = False
        if params.mode == "rigid_body":
            M0 = pin.crba(model, self.data, self.q_rest)
            # older Pinocchio versions fill only the upper triangle
            self._symmetrise = not np.allclose(M0, M0.T)
            if self._symmetrise:
                M0 = np.triu(M0) + np.triu(M0, 1).T
            self.inertia_scale = float(np.sum(self.inertia) / np.trace(M0))
        self._diag = np.diag_indices(n)

    def set_rest(self, q_rest: np.ndarray) -> None:
        self.q_rest = np.array(q_rest, dtype=float)

    def set_stiffness(self, stiffness: np.ndarray) -> None:
        """Change k_sp [N m/rad] (e.g. to settle on a joint-space goal)."""
        k = np.asarray(stiffness, float)
        if k.shape != self.stiffness.shape or not np.all(k >= 0):
            raise ValueError(f"stiffness: expected {self.stiffness.size} values >= 0")
        self.stiffness = k.copy()
        dt = self.dt
        self._lhs_diag = self.inertia + dt * self.damping + dt * dt * self.stiffness
        self._extra_diag = dt * self.damping + dt * dt * self.stiffness

    def accelerationless_speed(self, tau: np.ndarray) -> np.ndarray:
        """Steady joint speed tau / beta [rad/s] (for diagnostics)."""
        with np.errstate(divide="ignore"):
            return np.where(self.damping > 0, tau / np.where(self.damping > 0, self.damping, 1.0), np.inf)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One implicit step of eq (15).  Returns ``(q+, qd+)`` [rad, rad/s]."""
        dt = self.dt
        rhs_force = tau - self.stiffness * (q - self.q_rest)
        if self.params.mode == "paper":
            v_new = (self.inertia * v + dt * rhs_force) / self._lhs_diag
        else:
            M = pin.crba(self.model, self.data, q)
            if self._symmetrise:
                M = np.triu(M) + np.triu(M, 1).T
            M = M * self.inertia_scale
            A = M.copy()
            A[self._diag] += self._extra_diag
            v_new = np.linalg.solve(A, M @ v + dt * rhs_force)
        q_new = q + dt * v_new
        low = q_new < self.lower
        high = q_new > self.upper
        if low.any() or high.any():
            q_new = np.clip(q_new, self.lower, self.upper)
            v_new = np.where(low | high, 0.0, v_new)
        return q_new, v_new
