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

**Stability of the step** (tau = 0, q_rest = 0; ``tests/test_field_corrections.py``).
For one joint of the paper mode, with D = I + dt beta + dt^2 k:

    [q+ ]   [ 1 - dt^2 k / D   dt I / D ] [q ]
    [qd+] = [   - dt k / D       I / D  ] [qd]  = A [q; qd]

    trace A = (2 I + dt beta) / D,   det A = I / D,
    eigenvalues: roots of  D lam^2 - (2 I + dt beta) lam + I = 0,
    lam = (2 I + dt beta +- dt sqrt(beta^2 - 4 I k)) / (2 D).

* k > 0, beta >= 0 (I > 0): the spectral radius is < 1 for every dt > 0.  If
  beta^2 < 4 I k the pair is complex with |lam| = sqrt(I / D) < 1; otherwise
  both roots are real and in (0, 1), because sqrt(beta^2 - 4 I k) < beta + 2 dt k.
* k = 0 (a free joint): the eigenvalues are exactly 1, with eigenvector
  (q, qd) = (1, 0), and I / (I + dt beta), which is < 1 if beta > 0.  The
  position is only marginally stable: a displaced free joint stays where it
  is, and a constant torque makes it drift (at tau / beta).  With beta = 0 as
  well, A = [[1, dt], [0, 1]], a Jordan block: q grows linearly with qd.

The same holds in ``rigid_body`` mode with M frozen over the step: each
eigenpair (lam, x) of the 2n x 2n update solves the scalar quadratic above
with I, beta, k replaced by x^H M x, x^H diag(beta) x, x^H diag(k) x; so the
spectral radius is < 1 when every k_sp > 0 and exactly 1 when some k_sp = 0.
This is a statement about the linear spring-damper part only: tau depends on
q through the virtual forces, and the joint-limit clamp is not linear.

**Rest position.**  The paper's joints "spring back to [their] initial
position": ``q_rest`` is the start configuration.

**Joint limits** (not in the paper): after each step q is clamped to the URDF
limits and the velocity of a clamped joint is set to zero.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from vfplan_pin.config import DynamicsParams
from vfplan_pin.errors import ConfigError
from vfplan_pin.forces import kernels
from vfplan_pin.forces.arguments import count, number, real_array, vector

__all__ = ["SpringDamperDynamics", "critical_stiffness"]


class SpringDamperDynamics:
    """Implicit integrator of eq (15) for one robot.

    Args:
        model: Pinocchio model (``rigid_body`` mode uses its CRBA).
        params: Mode, dt, I, k_sp, beta.
        q_rest: Spring rest configuration [rad].
        lower, upper: Joint limits [rad] (``-inf``/``inf``: none).

    Raises:
        ConfigError: ``params`` with per-joint vectors of another length than the model's joints,
            an inertia <= 0 in ``paper`` mode, or ``q_rest``/``lower``/``upper`` that are not
            ``nv`` numbers (``q_rest`` finite, ``lower <= upper``).
    """

    def __init__(self, model: pin.Model, params: DynamicsParams, q_rest: np.ndarray,
                 lower: np.ndarray, upper: np.ndarray):
        if not isinstance(params, DynamicsParams):
            raise ConfigError("SpringDamperDynamics.params", "a DynamicsParams", type(params).__name__)
        n = model.nv
        if model.nq != n:
            raise ConfigError("SpringDamperDynamics.model", "a model with nq == nv (revolute and prismatic joints)",
                              f"nq={model.nq}, nv={n}")
        self.model = model
        self.data = model.createData()
        self.params = params
        self.dt = float(params.dt)
        self.inertia = np.array(params.inertia_vector(n), dtype=float)
        self.stiffness = np.array(params.stiffness_vector(n), dtype=float)
        self.damping = np.array(params.damping_vector(n), dtype=float)
        for name, v in (("inertia", self.inertia), ("stiffness", self.stiffness), ("damping", self.damping)):
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise ConfigError(f"DynamicsParams.{name}", f"{n} finite values (one per joint)", v.tolist())
        if params.mode == "paper" and not np.all(self.inertia > 0):
            raise ConfigError("DynamicsParams.inertia", "values > 0 in paper mode", self.inertia.tolist())
        self._n = n
        self._says = (f"{n} finite joint positions [rad]", f"{n} finite joint velocities [rad/s]",
                      f"{n} finite joint torques [N m]")
        self.q_rest = self._rest(q_rest, "SpringDamperDynamics.q_rest")
        key = "SpringDamperDynamics"
        self.lower = real_array(lower, f"{key}.lower", (n,), f"{n} lower joint limits [rad]", finite=False)
        self.upper = real_array(upper, f"{key}.upper", (n,), f"{n} upper joint limits [rad]", finite=False)
        if not np.all(self.lower <= self.upper):  # also refuses NaN
            raise ConfigError(f"{key}.lower", "limits with lower <= upper, not NaN",
                              [self.lower.tolist(), self.upper.tolist()])
        dt = self.dt
        self._lhs_diag = self.inertia + dt * self.damping + dt * dt * self.stiffness
        self._extra_diag = dt * self.damping + dt * dt * self.stiffness
        self.inertia_scale = 1.0
        if params.mode == "rigid_body":
            # the kernel reads only M's upper triangle (some Pinocchio versions fill no more)
            self.inertia_scale = float(np.sum(self.inertia) / np.trace(pin.crba(model, self.data, self.q_rest)))

    def _rest(self, q_rest: np.ndarray, key: str) -> np.ndarray:
        return vector(q_rest, self._n, key, f"{self._n} finite joint positions [rad]").copy()

    def set_rest(self, q_rest: np.ndarray) -> None:
        """Move the springs' rest to ``q_rest`` [rad] (``nv`` finite values, or :class:`ConfigError`)."""
        self.q_rest = self._rest(q_rest, "SpringDamperDynamics.set_rest.q_rest")

    def set_stiffness(self, stiffness: np.ndarray) -> None:
        """Change k_sp [N m/rad] (e.g. to settle on a joint-space goal): ``nv`` finite values >= 0."""
        expected = f"{self._n} finite stiffnesses >= 0 [N m/rad]"
        k = vector(stiffness, self._n, "SpringDamperDynamics.set_stiffness.stiffness", expected)
        if not np.all(k >= 0):
            raise ConfigError("SpringDamperDynamics.set_stiffness.stiffness", expected, k.tolist())
        self.stiffness = k.copy()
        dt = self.dt
        self._lhs_diag = self.inertia + dt * self.damping + dt * dt * self.stiffness
        self._extra_diag = dt * self.damping + dt * dt * self.stiffness

    def accelerationless_speed(self, tau: np.ndarray) -> np.ndarray:
        """Steady joint speed tau / beta [rad/s] (for diagnostics; ``inf`` for a joint with no damping)."""
        tau = vector(tau, self._n, "SpringDamperDynamics.accelerationless_speed.tau", f"{self._n} finite torques [N m]")
        with np.errstate(divide="ignore"):
            return np.where(self.damping > 0, tau / np.where(self.damping > 0, self.damping, 1.0), np.inf)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One implicit step of eq (15).  Returns ``(q+, qd+)`` [rad, rad/s].

        Raises:
            ConfigError: ``q``, ``v`` or ``tau`` not ``nv`` finite numbers.
        """
        n, says = self._n, self._says
        q = vector(q, n, "SpringDamperDynamics.step.q", says[0])
        v = vector(v, n, "SpringDamperDynamics.step.v", says[1])
        tau = vector(tau, n, "SpringDamperDynamics.step.tau", says[2])
        return self._step(q, v, tau)

    def _step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` without the argument checks (the loops' per-iteration call)."""
        dt = self.dt
        if self.params.mode == "paper":
            q_new, v_new = np.empty_like(self.q_rest), np.empty_like(self.q_rest)
            kernels.paper_step(q, v, tau, self.inertia, self.damping, self.stiffness, self.q_rest, self._lhs_diag, dt,
                               self.lower, self.upper, q_new, v_new)
            return q_new, v_new
        M = pin.crba(self.model, self.data, q)
        q_new, v_new = np.empty_like(self.q_rest), np.empty_like(self.q_rest)
        kernels.rigid_step(M, self.inertia_scale, self._extra_diag, q, v, tau, self.stiffness, self.q_rest, dt,
                           self.lower, self.upper, q_new, v_new)
        return q_new, v_new


def critical_stiffness(params: DynamicsParams, nq: int, time_s: float = 1.0) -> np.ndarray:
    """Spring constants that make each joint of eq (15) critically damped: k = beta^2 / (4 I) [N m/rad].

    Never softer than ``I / (4 time_s^2)`` (so that a joint with zero damping
    still follows within about ``time_s`` [s]).  Used to track a moving rest
    configuration (path refinement) or settle on a goal configuration.

    Raises:
        ConfigError: ``time_s`` not a finite time > 0, ``nq`` < 1, or per-joint parameters of
            another length than ``nq``.
    """
    time_s = number(time_s, "critical_stiffness.time_s", "a finite time > 0 [s]", low=0.0, low_open=True)
    nq = count(nq, "critical_stiffness.nq", "a number of joints >= 1", low=1)
    inertia = np.array(params.inertia_vector(nq), float)
    beta = np.array(params.damping_vector(nq), float)
    for name, vec in (("inertia", inertia), ("damping", beta)):
        if vec.shape != (nq,):
            raise ConfigError(f"DynamicsParams.{name}", f"{nq} values (one per joint)", vec.tolist())
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(inertia > 0, beta * beta / (4.0 * np.where(inertia > 0, inertia, 1.0)), 0.0)
    return np.maximum(k, inertia / (4.0 * time_s * time_s))
