"""Design of the robust TCC-pressure observer (Hahn et al. 2002, Sec. 4; DESIGN.md section 4).

Model (states in the observer canonical form of the identified actuator, ``y = x1``)::

    x1' = -alpha x1 - beta (x2 + d v) + f + W      slip y [rad/s]; f [rad/s^2] known from CAN
    x2' = -a1 x2 + x3 + b1 v                       x2 [bar]
    x3' = -a2 x2 + b2 v                            x3 [bar/s]
    P_c = x2 + d v                                 clutch pressure [bar]; v in duty-% units

    alpha = c (1/I_e + 1/I_v) [1/s],   beta = k_c (1/I_e + 1/I_v) [rad/s^2 per bar]

The feed-through ``d`` of the identified actuator puts the known term ``-beta d v`` into the slip
row; it is part of the input vector ``B = [-beta d, b1, b2]``.

Observer (Walcott-Zak type)::

    x^' = A x^ + B v + [f, 0, 0] + L (y - x^1) + eta P^-1 C^T sat((y - x^1) / eps)

Design (``design_observer``): ``A22 = [[-a1, 1], [-a2, 0]]`` Hurwitz; ``A22^T P22 + P22 A22 = -Q22``;
``P = blockdiag(p11, P22)``; ``[l2, l3] = p11 P22^-1 [-beta, 0]`` so that the cross terms of
``(A - LC)^T P + P (A - LC)`` vanish and it equals ``-blockdiag(2 p11 (alpha + l1), Q22)``;
``l1 > -alpha``; ``eta = margin * p11 * rho`` with ``|W| <= rho``.

Uncertainty (``W`` = true minus nominal slip dynamics, valid for ``y >= 0``; the model's
``sgn(y)`` is taken as +1)::

    W = dT_e / I_e - T_v (1/I_v - 1/I_v,nom) + (alpha_nom - alpha) y + (beta_nom - beta) P_c

with ``dT_e`` the engine-torque estimate error [N m], ``T_v = T_t - T_l/(r_t r_f)`` [N m] and the
true ``c, k_c, I_v`` anywhere in their ranges (``I_e`` and ``T_p`` are taken as known). ``W`` is
affine in each of ``dT_e, T_v, 1/I_v, c, k_c, y, P_c`` separately, so ``max |W|`` over the box of
ranges is attained at one of its 2^7 corners: ``rho`` is that exact maximum (the sum of the
per-term maxima is reported beside it; it is never smaller).

Guaranteed bounds (``V = e^T P e``, ``e = x - x^``, ``Q = blockdiag(2 p11 (alpha + l1), Q22)``,
``mu = lambda_min(P^-1 Q)``; ``V' = -e^T Q e + 2 e1 (p11 W - eta sat(e1/eps))``):

* nominal (``W = 0``, any ``eta >= 0``): ``V(t) <= V(0) exp(-mu t)``;
* Luenberger (``eta = 0``): ``d sqrt(V)/dt <= -mu/2 sqrt(V) + sqrt(p11) rho`` (using ``|e1| <= sqrt(V/p11)``),
  so ``sqrt(V) -> <= 2 sqrt(p11) rho / mu``;
* robust (``eta = m p11 rho``, ``m >= 1``): outside the boundary layer the bracket is ``<= 0``; inside it
  is ``<= max_z (2 p11 rho z - 2 eta z^2/eps) = p11 rho eps / (2 m)``; so ``V -> <= p11 rho eps / (2 m mu)``.

From a level ``V`` the pressure error is ``|e2| <= sqrt(V (P^-1)_22)`` and the slip error
``|e1| <= sqrt(V / p11)``. Tighter, for the linear Luenberger observer: ``|e2| <= rho * int |h(t)| dt``
with ``h`` the impulse response of ``A - LC`` from the slip row to e2 (exact worst case; the same
number for the boundary-layer system holds for the robust observer while ``|e1| <= eps``).
Reference design (tests): rho 300 rad/s^2; Lyapunov bounds 5.25 bar (Luenberger, very conservative)
and 0.30 bar (robust); peak-to-peak 0.76 bar (Luenberger) and 0.047 bar (robust, in the layer).

All of these assume an exact actuator model and ``|W| <= rho``. They say nothing about actuator-model
error: inside the layer the robust observer's high slip-row gain keeps e1 ~ 0, so it corrects the
pressure states hardly at all and behaves like the pure predictor, while the Luenberger observer
corrects actuator-model error but lets W into the pressure estimate (DESIGN.md's trade-off; measured
in tests/test_observer.py::test_actuator_model_error_tradeoff).

``design_observer`` needs scipy (imported inside the function); everything else here is numpy only, so
the real-time TCU can ``ObserverDesign.from_dict`` a stored design without importing scipy.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = [
    "ActuatorTF",
    "MechanicalNominal",
    "ObserverDesign",
    "ObserverDesignError",
    "ObserverOptions",
    "UncertaintyRanges",
    "clutch_gain_nm_per_bar",
    "design_observer",
    "expm",
    "verify_design",
    "worst_case_uncertainty",
]

PA_PER_BAR = 1.0e5
_REL_TOL = 1e-9


class ObserverDesignError(ValueError):
    """A design input or a design check failed; the message is one line."""


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ObserverDesignError(f"{name} must be finite, got {value!r}")
    return value


def _range(name: str, pair: Sequence[float]) -> tuple[float, float]:
    if len(pair) != 2:
        raise ObserverDesignError(f"{name} must be a (min, max) pair, got {pair!r}")
    lo, hi = _finite(name, pair[0]), _finite(name, pair[1])
    if lo > hi:
        raise ObserverDesignError(f"{name} range is reversed: ({lo}, {hi})")
    return lo, hi


def clutch_gain_nm_per_bar(
    friction_coefficient: float, outer_radius_m: float, inner_radius_m: float, n_faces: int = 1
) -> float:
    """Clutch torque per pressure k_c = (2/3) pi mu N_f (R_o^3 - R_i^3) [N m/bar] (DESIGN.md section 2)."""
    return (
        (2.0 / 3.0)
        * math.pi
        * friction_coefficient
        * n_faces
        * (outer_radius_m**3 - inner_radius_m**3)
        * PA_PER_BAR
    )


@dataclass(frozen=True)
class ActuatorTF:
    """Identified actuator G(s) = (b1 s + b2)/(s^2 + a1 s + a2) + d, from v [duty-%] to P_c [bar].

    Units: b1 [bar/(s %)], b2 [bar/(s^2 %)], a1 [1/s], a2 [1/s^2], d [bar/%].
    """

    b1: float
    b2: float
    a1: float
    a2: float
    d: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            _finite(f"actuator.{f.name}", getattr(self, f.name))

    @property
    def static_gain_bar_per_pct(self) -> float:
        """G(0) = b2/a2 + d [bar/%] (a2 != 0)."""
        return self.b2 / self.a2 + self.d


@dataclass(frozen=True)
class MechanicalNominal:
    """Nominal mechanical parameters the TCU assumes (one gear: I_v is reflected to the turbine)."""

    inertia_engine_kgm2: float
    inertia_vehicle_kgm2: float
    damping_nms_per_rad: float
    clutch_gain_nm_per_bar: float

    def __post_init__(self) -> None:
        for f in fields(self):
            if _finite(f"mech.{f.name}", getattr(self, f.name)) <= 0.0:
                raise ObserverDesignError(f"mech.{f.name} must be > 0, got {getattr(self, f.name)}")

    @property
    def kappa_per_kgm2(self) -> float:
        """1/I_e + 1/I_v [1/(kg m^2)]."""
        return 1.0 / self.inertia_engine_kgm2 + 1.0 / self.inertia_vehicle_kgm2

    @property
    def alpha_per_s(self) -> float:
        """alpha = c (1/I_e + 1/I_v) [1/s]."""
        return self.damping_nms_per_rad * self.kappa_per_kgm2

    @property
    def beta_radps2_per_bar(self) -> float:
        """beta = k_c (1/I_e + 1/I_v) [rad/s^2 per bar]."""
        return self.clutch_gain_nm_per_bar * self.kappa_per_kgm2


@dataclass(frozen=True)
class UncertaintyRanges:
    """Ranges of the true mechanical parameters and the operating envelope that bound |W|.

    ``vehicle_torque_max_nm`` bounds |T_t - T_l/(r_t r_f)| [N m] (it multiplies the 1/I_v error).
    Slip and pressure bounds are the envelope over which the observer is expected to run; the model
    is the y >= 0 branch, so ``slip_min_radps`` must be >= 0.
    """

    damping_nms_per_rad: tuple[float, float]
    clutch_gain_nm_per_bar: tuple[float, float]
    inertia_vehicle_kgm2: tuple[float, float]
    torque_error_max_nm: float
    slip_max_radps: float
    pressure_max_bar: float
    vehicle_torque_max_nm: float = 0.0
    slip_min_radps: float = 0.0
    pressure_min_bar: float = 0.0

    def __post_init__(self) -> None:
        for name in ("damping_nms_per_rad", "clutch_gain_nm_per_bar", "inertia_vehicle_kgm2"):
            lo, hi = _range(f"uncertainty.{name}", getattr(self, name))
            if lo <= 0.0:
                raise ObserverDesignError(f"uncertainty.{name} must be > 0, got ({lo}, {hi})")
            object.__setattr__(self, name, (lo, hi))
        for name in ("torque_error_max_nm", "vehicle_torque_max_nm"):
            if _finite(f"uncertainty.{name}", getattr(self, name)) < 0.0:
                raise ObserverDesignError(f"uncertainty.{name} must be >= 0, got {getattr(self, name)}")
        _range("uncertainty.slip_min_radps..slip_max_radps", (self.slip_min_radps, self.slip_max_radps))
        _range(
            "uncertainty.pressure_min_bar..pressure_max_bar", (self.pressure_min_bar, self.pressure_max_bar)
        )
        if self.slip_min_radps < 0.0:
            raise ObserverDesignError(
                f"uncertainty.slip_min_radps must be >= 0 (model branch y >= 0), got {self.slip_min_radps}"
            )


@dataclass(frozen=True)
class ObserverOptions:
    """Design knobs.

    q22: Q22 as a scalar (q I), a diagonal pair, or a symmetric 2x2; None -> diag(1, 1/a2)
    (x3 scales like sqrt(a2) x2). p11 [-]: None -> 10 / beta^2 (moves the pressure-error poles
    moderately; the cross-term cancellation fixes the direction of [l2, l3], p11 its size).
    l1_per_s: slip-row gain, > -alpha. eps_radps: boundary layer of sat() [rad/s].
    eta_margin: eta = eta_margin * p11 * rho, >= 1.
    """

    q22: float | tuple[float, float] | tuple[tuple[float, float], tuple[float, float]] | None = None
    p11: float | None = None
    l1_per_s: float = 20.0
    eps_radps: float = 0.5
    eta_margin: float = 1.2

    def __post_init__(self) -> None:
        if self.p11 is not None and not _finite("options.p11", self.p11) > 0.0:
            raise ObserverDesignError(f"options.p11 must be > 0, got {self.p11}")
        _finite("options.l1_per_s", self.l1_per_s)
        if not _finite("options.eps_radps", self.eps_radps) > 0.0:
            raise ObserverDesignError(f"options.eps_radps must be > 0, got {self.eps_radps}")
        if not _finite("options.eta_margin", self.eta_margin) >= 1.0:
            raise ObserverDesignError(f"options.eta_margin must be >= 1, got {self.eta_margin}")
        if isinstance(self.q22, list):
            object.__setattr__(self, "q22", _tuplify(self.q22))


def _tuplify(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return tuple(_tuplify(v) for v in value)
    return value


def _q22_matrix(q22: Any, a2: float) -> np.ndarray:
    if q22 is None:
        if a2 <= 0.0:
            raise ObserverDesignError(f"default Q22 = diag(1, 1/a2) needs a2 > 0, got {a2}")
        q = np.diag([1.0, 1.0 / a2])
    else:
        arr = np.asarray(q22, dtype=float)
        if arr.ndim == 0:
            q = float(arr) * np.eye(2)
        elif arr.shape == (2,):
            q = np.diag(arr)
        elif arr.shape == (2, 2):
            q = arr
        else:
            raise ObserverDesignError(f"options.q22 must be a scalar, a pair or 2x2, got shape {arr.shape}")
    if not np.all(np.isfinite(q)) or not np.allclose(q, q.T, rtol=1e-12, atol=0.0):
        raise ObserverDesignError("options.q22 must be finite and symmetric")
    if np.linalg.eigvalsh(q).min() <= 0.0:
        raise ObserverDesignError("options.q22 must be positive definite")
    return q


def worst_case_uncertainty(mech: MechanicalNominal, unc: UncertaintyRanges) -> tuple[float, dict[str, float]]:
    """rho = max |W| over the corners of the uncertainty box [rad/s^2], and the per-term maxima.

    Terms: ``torque`` = dT_max/I_e; ``inertia`` = T_v,max max|1/I_v - 1/I_v,nom|;
    ``damping`` = max|alpha_nom - alpha| * max|y|; ``clutch_gain`` = max|beta_nom - beta| * max|P_c|;
    ``sum`` = their sum (>= rho); ``rho`` = the exact corner maximum.
    """
    ie = mech.inertia_engine_kgm2
    s_nom = 1.0 / mech.inertia_vehicle_kgm2
    a_nom, b_nom = mech.alpha_per_s, mech.beta_radps2_per_bar
    c_rng = unc.damping_nms_per_rad
    k_rng = unc.clutch_gain_nm_per_bar
    s_rng = (1.0 / unc.inertia_vehicle_kgm2[1], 1.0 / unc.inertia_vehicle_kgm2[0])
    dt_rng = (-unc.torque_error_max_nm, unc.torque_error_max_nm)
    tv_rng = (-unc.vehicle_torque_max_nm, unc.vehicle_torque_max_nm)
    y_rng = (unc.slip_min_radps, unc.slip_max_radps)
    p_rng = (unc.pressure_min_bar, unc.pressure_max_bar)

    rho = 0.0
    for dt, tv, s, c, k, y, p in itertools.product(dt_rng, tv_rng, s_rng, c_rng, k_rng, y_rng, p_rng):
        kap = 1.0 / ie + s
        w = dt / ie - tv * (s - s_nom) + (a_nom - c * kap) * y + (b_nom - k * kap) * p
        rho = max(rho, abs(w))

    d_alpha = max(abs(a_nom - c * (1.0 / ie + s)) for c in c_rng for s in s_rng)
    d_beta = max(abs(b_nom - k * (1.0 / ie + s)) for k in k_rng for s in s_rng)
    terms = {
        "torque": unc.torque_error_max_nm / ie,
        "inertia": unc.vehicle_torque_max_nm * max(abs(s - s_nom) for s in s_rng),
        "damping": d_alpha * max(abs(y) for y in y_rng),
        "clutch_gain": d_beta * max(abs(p) for p in p_rng),
    }
    terms["sum"] = sum(terms.values())
    terms["rho"] = rho
    return rho, terms


@dataclass(frozen=True)
class ObserverDesign:
    """A checked observer design. Matrices are tuples of floats; ``to_dict``/``from_dict`` round-trip.

    Stored: the inputs, the resolved ``q22``, ``p11``, ``p22`` (Lyapunov solution), the gain
    ``gain_l = [l1, l2, l3]`` [1/s, bar/(rad), bar/(rad s)], ``eta`` (slip-row switching amplitude is
    ``eta/p11`` [rad/s^2]), ``eps_radps`` and ``rho_radps2`` with its terms. Everything else is
    derived (numpy only) by the properties below.
    """

    actuator: ActuatorTF
    mech: MechanicalNominal
    uncertainty: UncertaintyRanges
    options: ObserverOptions
    q22: tuple[tuple[float, float], tuple[float, float]]
    p11: float
    p22: tuple[tuple[float, float], tuple[float, float]]
    gain_l: tuple[float, float, float]
    eta: float
    eps_radps: float
    rho_radps2: float
    rho_terms: Mapping[str, float]

    # ---- derived model matrices -------------------------------------------------------------
    @property
    def alpha_per_s(self) -> float:
        return self.mech.alpha_per_s

    @property
    def beta_radps2_per_bar(self) -> float:
        return self.mech.beta_radps2_per_bar

    @property
    def a_matrix(self) -> np.ndarray:
        """Nominal A (3x3) of x = [y, x2, x3]."""
        act, al, be = self.actuator, self.alpha_per_s, self.beta_radps2_per_bar
        return np.array([[-al, -be, 0.0], [0.0, -act.a1, 1.0], [0.0, -act.a2, 0.0]])

    @property
    def b_vector(self) -> np.ndarray:
        """Input vector of v [duty-%]: [-beta d, b1, b2]."""
        act = self.actuator
        return np.array([-self.beta_radps2_per_bar * act.d, act.b1, act.b2])

    @property
    def l_vector(self) -> np.ndarray:
        return np.array(self.gain_l, dtype=float)

    @property
    def p_matrix(self) -> np.ndarray:
        p = np.zeros((3, 3))
        p[0, 0] = self.p11
        p[1:, 1:] = np.array(self.p22)
        return p

    @property
    def a_observer(self) -> np.ndarray:
        """A - L C (error dynamics of the Luenberger part)."""
        a = self.a_matrix
        a[:, 0] -= self.l_vector
        return a

    @property
    def q_matrix(self) -> np.ndarray:
        """-( (A-LC)^T P + P (A-LC) ); block-diagonal when the matching condition holds."""
        al, p = self.a_observer, self.p_matrix
        return -(al.T @ p + p @ al)

    @property
    def switching_gain_radps2(self) -> float:
        """eta / p11: amplitude of the switching term in the slip row [rad/s^2]."""
        return self.eta / self.p11

    @property
    def boundary_layer_gain_per_s(self) -> float:
        """eta / (p11 eps): extra slip-row gain inside the boundary layer [1/s]."""
        return self.eta / (self.p11 * self.eps_radps)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A - L C [1/s], sorted by real part."""
        ev = np.linalg.eigvals(self.a_observer)
        return ev[np.argsort(ev.real)]

    @property
    def eigenvalues_boundary_layer(self) -> np.ndarray:
        """Eigenvalues of A - (L + eta/(p11 eps) e1) C: the observer inside the boundary layer."""
        a = self.a_observer
        a[0, 0] -= self.boundary_layer_gain_per_s
        ev = np.linalg.eigvals(a)
        return ev[np.argsort(ev.real)]

    @property
    def decay_rate_per_s(self) -> float:
        """mu = lambda_min(P^-1 Q): V' <= -mu V for W = 0 [1/s]."""
        chol = np.linalg.cholesky(self.p_matrix)
        ci = np.linalg.inv(chol)
        return float(np.linalg.eigvalsh(ci @ self.q_matrix @ ci.T).min())

    def _level_to_bounds(self, v_level: float) -> dict[str, float]:
        pinv = np.linalg.inv(self.p_matrix)
        return {
            "lyapunov_level": v_level,
            "slip_radps": math.sqrt(v_level / self.p11),
            "pressure_bar": math.sqrt(v_level * pinv[1, 1]),
        }

    def ultimate_bounds(self, eta: float | None = None) -> dict[str, float]:
        """Guaranteed ultimate error bounds for |W| <= rho and an exact actuator model (module doc).

        ``eta=None`` uses the design's eta; ``eta=0`` gives the Luenberger bound.
        """
        eta = self.eta if eta is None else float(eta)
        mu, rho, p11 = self.decay_rate_per_s, self.rho_radps2, self.p11
        if eta <= 0.0:
            level = 4.0 * p11 * rho**2 / mu**2
        else:
            m = eta / (p11 * rho) if rho > 0.0 else math.inf
            if m < 1.0 - _REL_TOL:
                raise ObserverDesignError(f"eta = {eta} is below p11 * rho = {p11 * rho}: no robust bound")
            level = p11 * rho * self.eps_radps / (2.0 * m * mu) if math.isfinite(m) else 0.0
        return self._level_to_bounds(level)

    def nominal_pressure_error_bound_bar(self, initial_error: Sequence[float], t_s: float) -> float:
        """Guaranteed |pressure error| at t for W = 0 and any eta >= 0: sqrt(V0 e^{-mu t} (P^-1)_22)."""
        e0 = np.asarray(initial_error, dtype=float)
        v0 = float(e0 @ self.p_matrix @ e0)
        pinv = np.linalg.inv(self.p_matrix)
        return math.sqrt(v0 * pinv[1, 1]) * math.exp(-0.5 * self.decay_rate_per_s * t_s)

    def nominal_convergence_time_s(self, initial_error: Sequence[float], tol_bar: float) -> float:
        """Time after which the nominal pressure error is guaranteed below tol_bar [s]."""
        b0 = self.nominal_pressure_error_bound_bar(initial_error, 0.0)
        if b0 <= tol_bar:
            return 0.0
        return 2.0 / self.decay_rate_per_s * math.log(b0 / tol_bar)

    def peak_pressure_gain_bar_per_radps2(self, boundary_layer: bool = False) -> float:
        """Peak-to-peak gain from W [rad/s^2] to the pressure error [bar]: integral of |h(t)| dt.

        ``h`` is the impulse response from the slip row to e2 of the linear error dynamics: A - LC
        (Luenberger; then ``rho`` times this is an exact worst-case bound), or, with
        ``boundary_layer=True``, A - (L + eta/(p11 eps) e1) C (the robust observer while |e1| <= eps).
        """
        a = self.a_observer
        if boundary_layer:
            a[0, 0] -= self.boundary_layer_gain_per_s
        ev = np.linalg.eigvals(a)
        dt = 0.02 / float(np.abs(ev).max())
        t_end = 40.0 / float(-ev.real.max())
        n = int(math.ceil(t_end / dt))
        phi = expm(a * dt)
        x = np.array([1.0, 0.0, 0.0])
        h = np.empty(n + 1)
        for i in range(n + 1):
            h[i] = abs(x[1])
            x = phi @ x
        return float(dt * (h.sum() - 0.5 * (h[0] + h[-1])))

    def report(self) -> dict[str, Any]:
        """Derived numbers for humans (plain floats); ignored by ``from_dict``."""
        return {
            "alpha_per_s": self.alpha_per_s,
            "beta_radps2_per_bar": self.beta_radps2_per_bar,
            "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues],
            "eigenvalues_boundary_layer": [
                [float(e.real), float(e.imag)] for e in self.eigenvalues_boundary_layer
            ],
            "decay_rate_per_s": self.decay_rate_per_s,
            "switching_gain_radps2": self.switching_gain_radps2,
            "boundary_layer_gain_per_s": self.boundary_layer_gain_per_s,
            "ultimate_bound_luenberger": self.ultimate_bounds(0.0),
            "ultimate_bound_robust": self.ultimate_bounds() if self.eta > 0.0 else None,
            "peak_pressure_error_luenberger_bar": self.rho_radps2 * self.peak_pressure_gain_bar_per_radps2(),
            "peak_pressure_error_boundary_layer_bar": self.rho_radps2
            * self.peak_pressure_gain_bar_per_radps2(boundary_layer=True),
            "checks": check_residuals(self),
        }

    # ---- serialisation ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain floats/lists/dicts (YAML- and JSON-safe); includes a derived ``report``."""

        def plain(obj: Any) -> Any:
            if isinstance(obj, (tuple, list)):
                return [plain(v) for v in obj]
            if isinstance(obj, Mapping):
                return {str(k): plain(v) for k, v in obj.items()}
            if obj is None:
                return None
            return float(obj)

        out: dict[str, Any] = {}
        for sub in ("actuator", "mech", "uncertainty", "options"):
            obj = getattr(self, sub)
            out[sub] = {f.name: plain(getattr(obj, f.name)) for f in fields(obj)}
        for name in ("q22", "p11", "p22", "gain_l", "eta", "eps_radps", "rho_radps2", "rho_terms"):
            out[name] = plain(getattr(self, name))
        out["report"] = plain_report(self.report())
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ObserverDesign:
        """Rebuild and re-check a design written by ``to_dict`` (numpy only; raises ObserverDesignError)."""
        try:
            unc = dict(data["uncertainty"])
            for name in ("damping_nms_per_rad", "clutch_gain_nm_per_bar", "inertia_vehicle_kgm2"):
                unc[name] = tuple(unc[name])
            design = cls(
                actuator=ActuatorTF(**data["actuator"]),
                mech=MechanicalNominal(**data["mech"]),
                uncertainty=UncertaintyRanges(**unc),
                options=ObserverOptions(**data["options"]),
                q22=_tuplify(data["q22"]),
                p11=float(data["p11"]),
                p22=_tuplify(data["p22"]),
                gain_l=_tuplify(data["gain_l"]),
                eta=float(data["eta"]),
                eps_radps=float(data["eps_radps"]),
                rho_radps2=float(data["rho_radps2"]),
                rho_terms={str(k): float(v) for k, v in dict(data.get("rho_terms", {})).items()},
            )
        except (KeyError, TypeError) as exc:
            raise ObserverDesignError(f"bad observer design data: {type(exc).__name__}: {exc}") from None
        verify_design(design)
        return design


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix, numpy only: scaling and squaring + degree-18 Taylor.

    The matrix is scaled to ||a/2^s||_1 <= 0.5 (Taylor truncation < 0.5^19/19! ~ 2e-23 relative);
    agrees with scipy.linalg.expm to ~1e-15 on the observer's matrices (tests).
    """
    a = np.asarray(a, dtype=float)
    norm = float(np.linalg.norm(a, 1))
    s = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    x = a / (2.0**s)
    result = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for i in range(1, 19):
        term = term @ x / i
        result = result + term
    for _ in range(s):
        result = result @ result
    return result


def plain_report(report: Mapping[str, Any]) -> dict[str, Any]:
    def conv(v: Any) -> Any:
        if isinstance(v, Mapping):
            return {str(k): conv(x) for k, x in v.items()}
        if isinstance(v, (list, tuple, np.ndarray)):
            return [conv(x) for x in v]
        if v is None or isinstance(v, bool):
            return v
        return float(v)

    return conv(report)


def check_residuals(design: ObserverDesign) -> dict[str, float]:
    """Relative residuals of the design equations (all should be ~1e-15)."""
    act = design.actuator
    a22 = np.array([[-act.a1, 1.0], [-act.a2, 0.0]])
    p22, q22 = np.array(design.p22), np.array(design.q22)
    lyap = float(np.linalg.norm(a22.T @ p22 + p22 @ a22 + q22) / np.linalg.norm(q22))
    l2_expected = design.p11 * np.linalg.solve(p22, np.array([-design.beta_radps2_per_bar, 0.0]))
    l2 = np.array(design.gain_l[1:])
    gain = float(np.linalg.norm(l2 - l2_expected)) / max(float(np.linalg.norm(l2_expected)), 1e-300)
    m = -design.q_matrix
    cross = float(np.linalg.norm(m[0, 1:]) / np.linalg.norm(m))
    return {"lyapunov": lyap, "gain": gain, "cross_term": cross}


def _check_hurwitz_a22(act: ActuatorTF) -> None:
    ev = np.linalg.eigvals(np.array([[-act.a1, 1.0], [-act.a2, 0.0]]))
    if not np.all(ev.real < 0.0):
        raise ObserverDesignError(
            f"actuator A22 is not Hurwitz (a1={act.a1}, a2={act.a2}, eigenvalues {np.round(ev, 6).tolist()})"
        )


def verify_design(design: ObserverDesign) -> None:
    """Run every design check; raise ObserverDesignError (one line) on the first failure. numpy only."""
    act, mech = design.actuator, design.mech
    _check_hurwitz_a22(act)
    arrays = {
        "q22": np.array(design.q22, dtype=float),
        "p22": np.array(design.p22, dtype=float),
    }
    for name, arr in arrays.items():
        if arr.shape != (2, 2) or not np.all(np.isfinite(arr)):
            raise ObserverDesignError(f"{name} must be a finite 2x2 matrix")
        if not np.allclose(arr, arr.T, rtol=1e-9, atol=0.0):
            raise ObserverDesignError(f"{name} is not symmetric")
        if np.linalg.eigvalsh(arr).min() <= 0.0:
            raise ObserverDesignError(f"{name} is not positive definite")
    if len(design.gain_l) != 3 or not all(math.isfinite(g) for g in design.gain_l):
        raise ObserverDesignError("gain_l must be three finite numbers")
    if not (math.isfinite(design.p11) and design.p11 > 0.0):
        raise ObserverDesignError(f"p11 must be > 0, got {design.p11}")
    if not design.gain_l[0] > -mech.alpha_per_s:
        raise ObserverDesignError(f"l1 = {design.gain_l[0]} must exceed -alpha = {-mech.alpha_per_s}")
    if not (math.isfinite(design.eps_radps) and design.eps_radps > 0.0):
        raise ObserverDesignError(f"eps_radps must be > 0, got {design.eps_radps}")
    if not (math.isfinite(design.rho_radps2) and design.rho_radps2 >= 0.0):
        raise ObserverDesignError(f"rho_radps2 must be >= 0, got {design.rho_radps2}")
    if not (math.isfinite(design.eta) and design.eta >= design.p11 * design.rho_radps2 * (1.0 - _REL_TOL)):
        raise ObserverDesignError(
            f"eta = {design.eta} is below p11 * rho = {design.p11 * design.rho_radps2} (no robustness)"
        )
    res = check_residuals(design)
    if res["lyapunov"] > _REL_TOL:
        raise ObserverDesignError(
            f"Lyapunov residual {res['lyapunov']:.3e} exceeds {_REL_TOL:g} (P22 does not solve it)"
        )
    if res["gain"] > _REL_TOL:
        raise ObserverDesignError(
            f"[l2, l3] differ from p11 P22^-1 [-beta, 0] by {res['gain']:.3e} (relative)"
        )
    if res["cross_term"] > _REL_TOL:
        raise ObserverDesignError(
            f"cross terms of (A-LC)^T P + P (A-LC) do not cancel: {res['cross_term']:.3e}"
        )
    q = design.q_matrix
    qmin = float(np.linalg.eigvalsh(0.5 * (q + q.T)).min())
    if qmin <= 0.0:
        raise ObserverDesignError(
            f"(A-LC)^T P + P (A-LC) is not negative definite (max eigenvalue {-qmin:.3e})"
        )
    ev = np.linalg.eigvals(design.a_observer)
    if not np.all(ev.real < 0.0):
        raise ObserverDesignError(f"A - LC is not Hurwitz (eigenvalues {np.round(ev, 6).tolist()})")


def design_observer(
    actuator: ActuatorTF,
    mech: MechanicalNominal,
    uncertainty: UncertaintyRanges,
    options: ObserverOptions | None = None,
) -> ObserverDesign:
    """Design the robust observer (module docstring) and verify it; raises ObserverDesignError."""
    from scipy.linalg import solve_continuous_lyapunov  # design time only: keep scipy out of the TCU

    options = options or ObserverOptions()
    _check_hurwitz_a22(actuator)
    a22 = np.array([[-actuator.a1, 1.0], [-actuator.a2, 0.0]])
    for name, (lo, hi), nom in (
        ("damping_nms_per_rad", uncertainty.damping_nms_per_rad, mech.damping_nms_per_rad),
        ("clutch_gain_nm_per_bar", uncertainty.clutch_gain_nm_per_bar, mech.clutch_gain_nm_per_bar),
        ("inertia_vehicle_kgm2", uncertainty.inertia_vehicle_kgm2, mech.inertia_vehicle_kgm2),
    ):
        if not lo <= nom <= hi:
            raise ObserverDesignError(
                f"nominal {name} = {nom} lies outside its uncertainty range ({lo}, {hi})"
            )

    alpha, beta = mech.alpha_per_s, mech.beta_radps2_per_bar
    l1 = float(options.l1_per_s)
    if not l1 > -alpha:
        raise ObserverDesignError(f"options.l1_per_s = {l1} must exceed -alpha = {-alpha}")
    q22 = _q22_matrix(options.q22, actuator.a2)
    p22 = solve_continuous_lyapunov(a22.T, -q22)
    p22 = 0.5 * (p22 + p22.T)
    p11 = float(options.p11) if options.p11 is not None else 10.0 / beta**2
    l23 = p11 * np.linalg.solve(p22, np.array([-beta, 0.0]))
    rho, terms = worst_case_uncertainty(mech, uncertainty)
    eta = options.eta_margin * p11 * rho

    def tup2(m: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        return ((float(m[0, 0]), float(m[0, 1])), (float(m[1, 0]), float(m[1, 1])))

    design = ObserverDesign(
        actuator=actuator,
        mech=mech,
        uncertainty=uncertainty,
        options=options,
        q22=tup2(q22),
        p11=p11,
        p22=tup2(p22),
        gain_l=(l1, float(l23[0]), float(l23[1])),
        eta=float(eta),
        eps_radps=float(options.eps_radps),
        rho_radps2=float(rho),
        rho_terms=terms,
    )
    verify_design(design)
    return design
