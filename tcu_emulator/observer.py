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

        self._const = (
            *(float(v) for v in phi.ravel()),
            *(float(v) for v in g0[:, 0]),  # v
            *(float(v) for v in g0[:, 1]),  # f
            *(float(v) for v in g0[:, 2]),  # y
            *(float(v) for v in g1[:, 1]),  # f slope
            *(float(v) for v in g1[:, 2]),  # y slope
            *(float(v) for v in g),
            c,
            1.0 / (1.0 - c),
            float(self.eps_radps),
        )
        self._range = range(n_sub)
        self._inv_n = 1.0 / n_sub
        self._linear = hold == "linear"
        self._switching = eta > 0.0
        self._d = float(design.actuator.d)
        self.reset(0.0)

    # ------------------------------------------------------------------------------------------
    def reset(
        self, slip_radps: float, pressure_bar: float = 0.0, x3: float | None = None, v: float | None = None
    ) -> None:
        """Set x1 = slip and the actuator states to the model's steady state at ``pressure_bar``.

        Steady state: v_ss = P/G(0), x2 = P - d v_ss, x3 = a1 x2 - b1 v_ss; ``x3`` overrides.
        ``v``: the input held until the next ``step`` (default v_ss). The next ``step`` interpolates
        the slip from ``slip_radps``.
        """
        act = self.design.actuator
        gain = act.b2 / act.a2 + act.d if act.a2 != 0.0 else 0.0
        v_ss = pressure_bar / gain if gain != 0.0 else 0.0
        self._x1 = float(slip_radps)
        self._x2 = float(pressure_bar - act.d * v_ss)
        self._x3 = float(act.a1 * self._x2 - act.b1 * v_ss) if x3 is None else float(x3)
        self._v_prev = float(v_ss if v is None else v)
        self._y_prev = float(slip_radps)
        self._f_prev = 0.0
        self._have_f = False
        self.pressure_bar = float(pressure_bar)
        self.innovation_radps = 0.0

    def adopt_state(self, other: RobustObserver) -> None:
        """Continue from ``other``'s estimate (same actuator model, e.g. the design of another gear)."""
        self._x1, self._x2, self._x3 = other._x1, other._x2, other._x3
        self._v_prev, self._y_prev, self._f_prev, self._have_f = other._v_prev, other._y_prev, other._f_prev, \
            other._have_f
        self.pressure_bar = other.pressure_bar
        self.innovation_radps = other.innovation_radps

    @property
    def state(self) -> tuple[float, float, float]:
        """(x1 [rad/s], x2 [bar], x3 [bar/s])."""
        return (self._x1, self._x2, self._x3)

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float:
        """Advance over the period that just ended (input: the previous ``v``); return x2 + d v [bar].

        slip_radps: y sampled now; v: the input commanded now [duty-%]; f_radps2: f sampled now.
        """
        (
            m11, m12, m13, m21, m22, m23, m31, m32, m33,
            gv1, gv2, gv3, gf1, gf2, gf3, gy1, gy2, gy3,
            hf1, hf2, hf3, hy1, hy2, hy3, g1, g2, g3,
            c, inv1mc, eps,
        ) = self._const  # fmt: skip
        y1 = slip_radps
        f1 = f_radps2
        if self._linear:
            y0 = self._y_prev
            f0 = self._f_prev if self._have_f else f1
        else:
            y0 = y1
            f0 = f1
        inv_n = self._inv_n
        dy = (y1 - y0) * inv_n
        df = (f1 - f0) * inv_n
        vh = self._v_prev  # the command the actuator saw during the period that just ended
        # input contribution of substep 0 and its increment per substep (v held, y and f linear)
        u1 = gv1 * vh + gf1 * f0 + gy1 * y0 + hf1 * df + hy1 * dy
        u2 = gv2 * vh + gf2 * f0 + gy2 * y0 + hf2 * df + hy2 * dy
        u3 = gv3 * vh + gf3 * f0 + gy3 * y0 + hf3 * df + hy3 * dy
        du1 = gf1 * df + gy1 * dy
        du2 = gf2 * df + gy2 * dy
        du3 = gf3 * df + gy3 * dy
        x1 = self._x1
        x2 = self._x2
        x3 = self._x3
        if self._switching:
            yj = y0
            for _ in self._range:
                ej = yj - x1
                dzj = ej - eps if ej > eps else (ej + eps if ej < -eps else 0.0)
                n1 = m11 * x1 + m12 * x2 + m13 * x3 + u1
                n2 = m21 * x1 + m22 * x2 + m23 * x3 + u2
                n3 = m31 * x1 + m32 * x2 + m33 * x3 + u3
                yj += dy
                e0 = yj - n1 + c * dzj
                dze = (e0 - eps if e0 > eps else (e0 + eps if e0 < -eps else 0.0)) * inv1mc
                corr = 0.5 * (dzj + dze)
                x1 = n1 - g1 * corr
                x2 = n2 - g2 * corr
                x3 = n3 - g3 * corr
                u1 += du1
                u2 += du2
                u3 += du3
        else:
            n1 = m11 * x1 + m12 * x2 + m13 * x3 + u1
            n2 = m21 * x1 + m22 * x2 + m23 * x3 + u2
            x3 = m31 * x1 + m32 * x2 + m33 * x3 + u3
            x1 = n1
            x2 = n2
        self._x1 = x1
        self._x2 = x2
        self._x3 = x3
        self._y_prev = y1
        self._f_prev = f1
        self._have_f = True
        self._v_prev = v
        self.innovation_radps = y1 - x1
        p = x2 + self._d * v
        self.pressure_bar = p
        return p
