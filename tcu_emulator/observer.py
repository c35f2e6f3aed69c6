"""Runtime robust pressure observer for the 100 Hz TCU task (numpy/math only, no scipy).

The continuous observer (see ``tcu_design.observer_design``)::

    x^' = A x^ + B v + [f, 0, 0] + L e + eta/p11 g sat(e/eps),    e = y - x^1,  g = p11 P^-1 C^T

(``g = e1`` for the block-diagonal P, ``[1, -K]`` for the full one) is rewritten around its boundary-layer
form. With ``k = eta/(p11 eps)`` and the dead zone ``dz(e) = e - eps sat(e/eps)`` (zero for |e| <= eps)::

    x^' = A_in x^ + B v + [f, 0, 0] + L_in y - k g dz(e),    A_in = A - L_in C,  L_in = L + k g

Discretisation (one ``step`` = ``dt_s``, split into ``substeps`` of ``h``):

* the linear part is exact: ``exp(A_in h)`` and the first-order-hold input matrices are computed
  once at construction (numpy scaling-and-squaring Taylor ``expm``), so inside the boundary layer,
  which is where a converged observer lives, the substep is the exact solution of the ODE;
* the dead-zone term (non-zero only outside the layer) is held at the trapezoidal mean of its
  values at the start and the end of the substep; the end value is solved in closed form (a scalar
  piecewise-linear equation, unique when ``c = k (Gamma0)_11 / 2 < 1``; ``c`` stays below ~1/2
  because the fast in-layer mode is integrated exactly). Construction checks ``c < 1`` and that the
  substep maps inside (``exp(A_in h)``) and outside the layer (``(I - g C/2)^-1 (exp(A_in h) + g C/2)``)
  have spectral radius < 1, else raises ValueError. The scheme is stable for any substep, but the
  reaching speed outside the layer is right only while ``|lambda_max(A_in)| h <~ 1``: ``substeps=None``
  picks ``N = ceil(|lambda_max(A_in)| dt)`` (at most 64; 8 for the reference design). Measured against
  an RK45 solution of the continuous ODE (tests/test_observer.py), the pressure agrees to ~1e-14 bar
  while the error stays in the layer, and to a few 1e-3 bar during a reaching phase.
* ``eta = 0`` (plain Luenberger) is linear: one exact step per period.

Timing. ``step(y_k, v_k, f_k)`` is called once per cycle after the controller has chosen the new
command, the same convention as the TCU's pure predictor (``actuator_model.Predictor.step(duty)``):
``v_k`` is the input commanded this cycle. The step advances the estimate over the period that just
ended, [t_{k-1}, t_k], during which the actuator saw the previous command ``v_{k-1}`` (zero-order
hold; the observer keeps it), and returns ``x2(t_k) + d v_k``. The sampled signals ``y`` and ``f``
are, by default (``hold="linear"``), linearly interpolated between the previous and the current
sample over that period (first-order hold, exact in the linear part); ``hold="zoh"`` holds the
current sample over the period instead (plain zero-order hold). Measured on the nominal closed loop
of the tests, the converged pressure error is 2.6e-5 bar (robust) / 5e-4 bar (Luenberger) with the
linear hold and ~1e-3 / ~1e-2 bar with the zero-order hold, which lags the slip by half a period.
"""

from __future__ import annotations

import math

import numpy as np

from tcu_emulator.kernels.observer_step import (
    INNOVATION,
    STATE_SIZE,
    X1,
    X2,
    X3,
    robust_observer_reset,
    robust_observer_step,
)
from tcu_emulator.linalg import expm
from tcu_emulator.observer_records import ObserverDesign

__all__ = ["MAX_AUTO_SUBSTEPS", "RobustObserver", "expm", "foh_matrices"]

MAX_AUTO_SUBSTEPS = 64


def foh_matrices(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation of x' = A x + B u with u linear over [0, h]: u(t) = u0 + (t/h) du.

    Returns (Phi, Gamma0, Gamma1) with x(h) = Phi x(0) + Gamma0 u0 + Gamma1 du.
    """
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = a * h
    big[:n, n : n + m] = b * h
    big[n : n + m, n + m :] = np.eye(m)
    e = expm(big)
    return e[:n, :n], e[:n, n : n + m], e[:n, n + m :]


class RobustObserver:
    """Walcott-Zak-type pressure observer; ``eta_override=0`` gives the plain Luenberger observer.

    ``step(slip_radps, v, f_radps2) -> pressure_bar``: slip y [rad/s] and the known slip-row term
    f [rad/s^2] sampled now, v [duty-%] the input commanded now (see Timing in the module doc).
    Returns the pressure estimate P_c = x2 + d v [bar]. Inputs must be finite (the caller deals
    with missing frames). No allocation in ``step``.
    """

    def __init__(
        self,
        design: ObserverDesign,
        dt_s: float = 0.01,
        eta_override: float | None = None,
        substeps: int | None = None,
        hold: str = "linear",
    ) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        if substeps is not None and (int(substeps) != substeps or substeps < 1):
            raise ValueError(f"substeps must be a positive integer or None, got {substeps}")
        if hold not in ("linear", "zoh"):
            raise ValueError(f"hold must be 'linear' or 'zoh', got {hold!r}")
        eta = design.eta if eta_override is None else float(eta_override)
        if not (math.isfinite(eta) and eta >= 0.0):
            raise ValueError(f"eta must be >= 0, got {eta}")
        self.design = design
        self.dt_s = float(dt_s)
        self.eta = eta
        self.eps_radps = design.eps_radps
        self.hold = hold
        self.boundary_layer_gain_per_s = eta / (design.p11 * design.eps_radps)
        k = self.boundary_layer_gain_per_s
        block_diagonal = design.is_block_diagonal
        l_in = design.l_vector.copy()
        if block_diagonal:
            l_in[0] += k
        else:  # the switching term's direction p11 P^-1 C^T = [1, -K]
            l_in += k * design.switching_direction
        a_in = design.a_matrix
        a_in[:, 0] -= l_in
        if eta == 0.0:
            n_sub = 1  # linear: one exact step
        elif substeps is None:
            fastest = float(np.abs(np.linalg.eigvals(a_in)).max())
            n_sub = min(MAX_AUTO_SUBSTEPS, max(1, math.ceil(fastest * self.dt_s)))
        else:
            n_sub = int(substeps)
        self.substeps = n_sub
        h = self.dt_s / n_sub
        columns: list[np.ndarray] = [np.asarray(design.b_vector, dtype=float), np.array([1.0, 0.0, 0.0]),
                                     np.asarray(l_in, dtype=float)]  # inputs (v, f, y)
        if not block_diagonal:
            columns.append(np.asarray(design.switching_direction, dtype=float))  # the dead zone's direction
        phi, g0, g1 = foh_matrices(a_in, np.column_stack(columns), h)
        g = k * (g0[:, 1] if block_diagonal else g0[:, 3])  # dead-zone correction vector: k Gamma0 [1, -K]
        c = 0.5 * float(g[0])
        if not c < 1.0:
            raise ValueError(f"substep too long for the boundary-layer gain (c = {c:.3f} >= 1): add substeps")
        c_row = np.array([[1.0, 0.0, 0.0]])
        m_out = np.linalg.solve(np.eye(3) - 0.5 * np.outer(g, c_row), phi + 0.5 * np.outer(g, c_row))
        self.spectral_radius_inside = float(np.abs(np.linalg.eigvals(phi)).max())
        self.spectral_radius_outside = float(np.abs(np.linalg.eigvals(m_out)).max())
        if not (self.spectral_radius_inside < 1.0 and self.spectral_radius_outside < 1.0):
            raise ValueError(
                "discrete observer map is not stable (spectral radii "
                f"{self.spectral_radius_inside:.4f} inside, {self.spectral_radius_outside:.4f} outside): "
                "add substeps"
            )
        self.phi, self.gamma0, self.gamma1, self.deadzone_vector = phi, g0, g1, g

        self._const = np.array((
            *phi.ravel(),
            *g0[:, 0],  # v
            *g0[:, 1],  # f
            *g0[:, 2],  # y
            *g1[:, 1],  # f slope
            *g1[:, 2],  # y slope
            *g,
            c,
            1.0 / (1.0 - c),
            float(self.eps_radps),
        ), dtype=float)
        self._state = np.zeros(STATE_SIZE)  # tcu_emulator.kernels.observer_step's layout
        self._linear = hold == "linear"
        self._switching = eta > 0.0
        self._d = float(design.actuator.d)
        act = design.actuator
        self._actuator = np.array((act.a1, act.a2, act.b1, act.b2, act.d), dtype=float)  # observer_step's A_* layout
        self.reset(0.0)
        # compiles the kernel (or loads it from numba's cache) now, not in the first cycle; on a scratch state
        robust_observer_step(self._const, self._state.copy(), self.substeps, self._linear, self._switching, self._d,
                             0.0, 0.0, 0.0)
        robust_observer_reset(self._actuator, self._state.copy(), 0.0, 0.0, 0.0, False, 0.0, False)

    # ------------------------------------------------------------------------------------------
    def reset(
        self, slip_radps: float, pressure_bar: float = 0.0, x3: float | None = None, v: float | None = None
    ) -> None:
        """Set x1 = slip and the actuator states to the model's steady state at ``pressure_bar``.

        Steady state: v_ss = P/G(0), x2 = P - d v_ss, x3 = a1 x2 - b1 v_ss; ``x3`` overrides.
        ``v``: the input held until the next ``step`` (default v_ss). The next ``step`` interpolates
        the slip from ``slip_radps``.
        """
        robust_observer_reset(self._actuator, self._state, float(slip_radps), float(pressure_bar),
                              0.0 if x3 is None else float(x3), x3 is not None, 0.0 if v is None else float(v),
                              v is not None)
        self.pressure_bar = float(pressure_bar)

    def adopt_state(self, other: RobustObserver) -> None:
        """Continue from ``other``'s estimate (same actuator model, e.g. the design of another gear)."""
        self._state[:] = other._state
        self.pressure_bar = other.pressure_bar

    @property
    def kernel_arrays(self) -> tuple:
        """What ``robust_observer_step`` takes besides the state: (constants, sub-steps, linear hold, switching, d)
        and the actuator row ``robust_observer_reset`` takes (read-only)."""
        return (self._const, self.substeps, self._linear, self._switching, self._d, self._actuator)

    @property
    def kernel_state(self) -> np.ndarray:
        """The state the kernels update in place (``observer_step``'s layout)."""
        return self._state

    @property
    def innovation_radps(self) -> float:
        """y - x1 after the last step (rad/s)."""
        return float(self._state[INNOVATION])

    @property
    def state(self) -> tuple[float, float, float]:
        """(x1 [rad/s], x2 [bar], x3 [bar/s])."""
        st = self._state
        return (float(st[X1]), float(st[X2]), float(st[X3]))

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float:
        """Advance over the period that just ended (input: the previous ``v``); return x2 + d v [bar].

        slip_radps: y sampled now; v: the input commanded now [duty-%]; f_radps2: f sampled now.
        """
        p = robust_observer_step(self._const, self._state, self.substeps, self._linear, self._switching, self._d,
                                 float(slip_radps), float(v), float(f_radps2))
        self.pressure_bar = p
        return p
