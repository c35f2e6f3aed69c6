"""The robust observer's design as the TCU reads it: plain records and their checks (numpy only, no scipy).

Hahn et al. 2002, Sec. 4; DESIGN.md section 4. States in the observer canonical form of the identified
actuator, ``y = x1``::

    x1' = -alpha x1 - beta (x2 + d v) + f + W      slip y [rad/s]; f [rad/s^2] known from CAN
    x2' = -a1 x2 + x3 + b1 v                       x2 [bar]
    x3' = -a2 x2 + b2 v                            x3 [bar/s]
    P_c = x2 + d v                                 clutch pressure [bar]; v in duty-% units

    alpha = c (1/I_e + 1/I_v) [1/s],   beta = k_c (1/I_e + 1/I_v) [rad/s^2 per bar]

:class:`ObserverDesign` holds a design (its inputs, ``P``, the gain ``L``, ``eta``, ``eps``, ``rho``) and
derives the matrices the runtime observer (:mod:`tcu_emulator.observer`) needs; ``from_dict`` rebuilds a
stored design and re-runs every design check (:func:`verify_design`), so the TCU never runs a design that
does not hold. How a design is made (scipy) and what it guarantees: :mod:`tcu_design.observer_design`,
:mod:`tcu_design.uncertainty`, :mod:`tcu_design.observer_bounds`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = [
    "REL_TOL",
    "ActuatorTF",
    "MechanicalNominal",
    "ObserverDesign",
    "ObserverDesignError",
    "ObserverOptions",
    "UncertaintyRanges",
    "ROBUST_DESIGNS",
    "BOUNDARY_LAYERS",
    "check_hurwitz_a22",
    "check_residuals",
    "sliding_gain_from_trust",
    "verify_design",
]

REL_TOL = 1e-9  # relative tolerance of the design checks
ROBUST_DESIGNS = ("blockdiag", "full")  # P = blockdiag(p11, P22) | full: blockdiag in sliding coordinates
BOUNDARY_LAYERS = ("fixed", "noise")  # eps as configured | sized from the slip resolution and torque noise
SLIP_RESOLUTION_RADPS = 0.1 * 2.0 * math.pi / 60.0  # SlipSpeed on CAN: 0.1 rpm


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
    robust_design: ``blockdiag`` (P = blockdiag(p11, P22): the switching term acts on the slip row only) or
    ``full`` (P = T^T blockdiag(p11, P22) T in the sliding coordinates zeta = T e, T = [[1, 0], [K, I]]: the
    switching term ``eta P^-1 C^T = eta/p11 [1, -K]`` reaches the pressure states; ``tcu_design.observer_design``).
    dc_trust [-] (``full``): the share of a slow slip-row residual the sliding mode reads as pressure,
    ``beta k3 / (a2 + beta k3)``, in [0, 1). band_gain_per_s (``full``): ``beta k2`` [1/s], >= 0, the
    sliding mode's extra correction of x2 from the slip row (it passes torque-estimate noise).
    boundary_layer: ``fixed`` (``eps_radps``) or ``noise``: eps = half the slip resolution plus the largest
    slip error the torque-estimate error bound alone drives in the linear (eta = 0) observer, so the switching
    term acts only on what the noise cannot explain. slip_resolution_radps: the slip signal's resolution [rad/s].
    """

    q22: float | tuple[float, float] | tuple[tuple[float, float], tuple[float, float]] | None = None
    p11: float | None = None
    l1_per_s: float = 20.0
    eps_radps: float = 0.5
    eta_margin: float = 1.2
    robust_design: str = "blockdiag"
    dc_trust: float = 0.0
    band_gain_per_s: float = 0.0
    boundary_layer: str = "fixed"
    slip_resolution_radps: float = SLIP_RESOLUTION_RADPS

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
        if self.robust_design not in ROBUST_DESIGNS:
            raise ObserverDesignError(f"options.robust_design must be one of {', '.join(ROBUST_DESIGNS)}, got "
                                      f"{self.robust_design!r}")
        if self.boundary_layer not in BOUNDARY_LAYERS:
            raise ObserverDesignError(f"options.boundary_layer must be one of {', '.join(BOUNDARY_LAYERS)}, got "
                                      f"{self.boundary_layer!r}")
        if not 0.0 <= _finite("options.dc_trust", self.dc_trust) < 1.0:
            raise ObserverDesignError(f"options.dc_trust must be in [0, 1), got {self.dc_trust}")
        if not _finite("options.band_gain_per_s", self.band_gain_per_s) >= 0.0:
            raise ObserverDesignError(f"options.band_gain_per_s must be >= 0, got {self.band_gain_per_s}")
        if self.robust_design == "blockdiag" and (self.dc_trust != 0.0 or self.band_gain_per_s != 0.0):
            raise ObserverDesignError("options.dc_trust and band_gain_per_s need robust_design 'full' "
                                      "(blockdiag keeps the pressure states out of the switching term)")
        if not _finite("options.slip_resolution_radps", self.slip_resolution_radps) >= 0.0:
            raise ObserverDesignError(f"options.slip_resolution_radps must be >= 0, got {self.slip_resolution_radps}")


def sliding_gain_from_trust(act: ActuatorTF, beta_radps2_per_bar: float, dc_trust: float,
                            band_gain_per_s: float) -> tuple[float, float]:
    """K = [k2, k3] of the sliding coordinates from the DC trust and the band gain (``ObserverOptions``).

    In the sliding mode (e1 = 0) the pressure error obeys ``e23' = (A22 - K beta C2) e23 + K W``, whose
    characteristic polynomial is ``s^2 + (a1 + beta k2) s + (a2 + beta k3)``; a slow W appears in the
    pressure estimate as ``dc_trust * W / beta`` with ``dc_trust = beta k3 / (a2 + beta k3)``.
    """
    k3 = dc_trust * act.a2 / (beta_radps2_per_bar * (1.0 - dc_trust))
    return (band_gain_per_s / beta_radps2_per_bar, k3)


def _tuplify(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return tuple(_tuplify(v) for v in value)
    return value


@dataclass(frozen=True)
class ObserverDesign:
    """A checked observer design. Matrices are tuples of floats; ``to_dict``/``from_dict`` round-trip.

    Stored: the inputs, the resolved ``q22``, ``p11``, ``p22`` (Lyapunov solution), the gain
    ``gain_l = [l1, l2, l3]`` [1/s, bar/(rad), bar/(rad s)], ``eta`` (slip-row switching amplitude is
    ``eta/p11`` [rad/s^2]), ``eps_radps`` and ``rho_radps2`` with its terms, and ``sliding_gain`` K =
    [k2, k3] [bar s/rad, bar/rad] of the sliding coordinates ``zeta = T e``, ``T = [[1, 0], [K, I]]``
    (zero: the block-diagonal design; then every derived matrix is the one of ``P = blockdiag(p11, P22)``).
    ``p22`` solves the Lyapunov equation of ``A22 - K beta C2`` (``A22`` for K = 0) and
    ``P = T^T blockdiag(p11, P22) T``. Everything else is derived (numpy only) by the properties below; the
    bound analysis is ``tcu_design.observer_bounds``.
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
    sliding_gain: tuple[float, float] = (0.0, 0.0)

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
    def is_block_diagonal(self) -> bool:
        return self.sliding_gain[0] == 0.0 and self.sliding_gain[1] == 0.0

    @property
    def transform(self) -> np.ndarray:
        """T (3x3): the sliding coordinates zeta = T e = [e1, e23 + K e1]."""
        t = np.eye(3)
        t[1:, 0] = self.sliding_gain
        return t

    @property
    def p_sliding(self) -> np.ndarray:
        """blockdiag(p11, P22): the Lyapunov matrix in the sliding coordinates."""
        p = np.zeros((3, 3))
        p[0, 0] = self.p11
        p[1:, 1:] = np.array(self.p22)
        return p

    @property
    def p_matrix(self) -> np.ndarray:
        """P = T^T blockdiag(p11, P22) T (blockdiag(p11, P22) when K = 0)."""
        if self.is_block_diagonal:
            return self.p_sliding
        t = self.transform
        return t.T @ self.p_sliding @ t

    @property
    def a_sliding(self) -> np.ndarray:
        """T A T^-1: the nominal A in the sliding coordinates (A when K = 0)."""
        if self.is_block_diagonal:
            return self.a_matrix
        t = self.transform
        return t @ self.a_matrix @ np.linalg.inv(t)

    @property
    def a22_sliding(self) -> np.ndarray:
        """A22 - K beta C2 (2x2): the pressure error's dynamics in the sliding mode e1 = 0."""
        return self.a_sliding[1:, 1:]

    @property
    def switching_direction(self) -> np.ndarray:
        """p11 P^-1 C^T = [1, -k2, -k3]: the direction of the switching term (e1 for the block-diagonal P)."""
        return np.array([1.0, -self.sliding_gain[0], -self.sliding_gain[1]])

    @property
    def a_observer(self) -> np.ndarray:
        """A - L C (error dynamics of the Luenberger part)."""
        a = self.a_matrix
        a[:, 0] -= self.l_vector
        return a

    @property
    def q_matrix(self) -> np.ndarray:
        """-( (A-LC)^T P + P (A-LC) ); block-diagonal when the matching condition holds (K = 0)."""
        al, p = self.a_observer, self.p_matrix
        return -(al.T @ p + p @ al)

    @property
    def q_sliding(self) -> np.ndarray:
        """The same in the sliding coordinates: T^-T Q T^-1; block-diagonal when the cross terms cancel."""
        if self.is_block_diagonal:
            return self.q_matrix
        ti = np.linalg.inv(self.transform)
        return ti.T @ self.q_matrix @ ti

    @property
    def switching_gain_radps2(self) -> float:
        """eta / p11: amplitude of the switching term in the slip row [rad/s^2]."""
        return self.eta / self.p11

    @property
    def boundary_layer_gain_per_s(self) -> float:
        """eta / (p11 eps): extra slip-row gain inside the boundary layer [1/s] (along switching_direction)."""
        return self.eta / (self.p11 * self.eps_radps)

    @property
    def a_boundary_layer(self) -> np.ndarray:
        """A - (L + eta/(p11 eps) [1, -K]) C: the observer's error dynamics inside the boundary layer."""
        a = self.a_observer
        a[:, 0] -= self.boundary_layer_gain_per_s * self.switching_direction
        return a

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A - L C [1/s], sorted by real part."""
        ev = np.linalg.eigvals(self.a_observer)
        return ev[np.argsort(ev.real)]

    @property
    def eigenvalues_boundary_layer(self) -> np.ndarray:
        """Eigenvalues of A - (L + eta/(p11 eps) [1, -K]) C: the observer inside the boundary layer."""
        ev = np.linalg.eigvals(self.a_boundary_layer)
        return ev[np.argsort(ev.real)]

    # ---- serialisation ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain floats/lists/dicts (YAML- and JSON-safe): the stored fields. The design file adds a derived
        ``report`` for humans (``tcu_design.observer_design.design_to_dict``); ``from_dict`` ignores it."""

        def plain(obj: Any) -> Any:
            if isinstance(obj, (tuple, list)):
                return [plain(v) for v in obj]
            if isinstance(obj, Mapping):
                return {str(k): plain(v) for k, v in obj.items()}
            if obj is None or isinstance(obj, str):
                return obj
            return float(obj)

        out: dict[str, Any] = {}
        for sub in ("actuator", "mech", "uncertainty", "options"):
            obj = getattr(self, sub)
            out[sub] = {f.name: plain(getattr(obj, f.name)) for f in fields(obj)}
        for name in ("q22", "p11", "p22", "gain_l", "eta", "eps_radps", "rho_radps2", "rho_terms", "sliding_gain"):
            out[name] = plain(getattr(self, name))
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
                sliding_gain=_tuplify(data.get("sliding_gain", (0.0, 0.0))),
            )
        except (KeyError, TypeError) as exc:
            raise ObserverDesignError(f"bad observer design data: {type(exc).__name__}: {exc}") from None
        verify_design(design)
        return design


def check_residuals(design: ObserverDesign) -> dict[str, float]:
    """Relative residuals of the design equations (all should be ~1e-15), in the sliding coordinates
    (the original ones for K = 0): the Lyapunov equation of ``A22 - K beta C2``, the gain
    ``[l2, l3] + K l1 = (T A T^-1)_21 + p11 P22^-1 [-beta, 0]``, the cross terms, and the structure
    ``P [1, -K] = p11 C^T`` (the switching term is ``eta P^-1 C^T sat``)."""
    a22 = design.a22_sliding
    p22, q22 = np.array(design.p22), np.array(design.q22)
    lyap = float(np.linalg.norm(a22.T @ p22 + p22 @ a22 + q22) / np.linalg.norm(q22))
    a_z = design.a_sliding
    l2_expected = a_z[1:, 0] + design.p11 * np.linalg.solve(p22, a_z[0, 1:])
    l2 = np.array(design.gain_l[1:]) + np.array(design.sliding_gain) * design.gain_l[0]
    gain = float(np.linalg.norm(l2 - l2_expected)) / max(float(np.linalg.norm(l2_expected)), 1e-300)
    m = -design.q_sliding
    cross = float(np.linalg.norm(m[0, 1:]) / np.linalg.norm(m))
    p = design.p_matrix
    structure = float(np.linalg.norm(p @ design.switching_direction - np.array([design.p11, 0.0, 0.0]))
                      / np.linalg.norm(p))
    return {"lyapunov": lyap, "gain": gain, "cross_term": cross, "structure": structure}


def check_hurwitz_a22(act: ActuatorTF) -> None:
    ev = np.linalg.eigvals(np.array([[-act.a1, 1.0], [-act.a2, 0.0]]))
    if not np.all(ev.real < 0.0):
        raise ObserverDesignError(
            f"actuator A22 is not Hurwitz (a1={act.a1}, a2={act.a2}, eigenvalues {np.round(ev, 6).tolist()})"
        )


def verify_design(design: ObserverDesign) -> None:
    """Run every design check; raise ObserverDesignError (one line) on the first failure. numpy only."""
    act, mech = design.actuator, design.mech
    check_hurwitz_a22(act)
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
    if len(design.sliding_gain) != 2 or not all(math.isfinite(k) for k in design.sliding_gain):
        raise ObserverDesignError("sliding_gain must be two finite numbers")
    if design.is_block_diagonal:
        if not design.gain_l[0] > -mech.alpha_per_s:
            raise ObserverDesignError(f"l1 = {design.gain_l[0]} must exceed -alpha = {-mech.alpha_per_s}")
    else:
        ev22 = np.linalg.eigvals(design.a22_sliding)
        if not np.all(ev22.real < 0.0):
            raise ObserverDesignError(f"sliding-mode pressure dynamics A22 - K beta C2 are not Hurwitz "
                                      f"(K = {list(design.sliding_gain)}, eigenvalues {np.round(ev22, 6).tolist()})")
        a11 = float(design.a_sliding[0, 0])
        if not design.gain_l[0] > a11:
            raise ObserverDesignError(f"l1 = {design.gain_l[0]} must exceed -alpha + beta k2 = {a11}")
    if not (math.isfinite(design.eps_radps) and design.eps_radps > 0.0):
        raise ObserverDesignError(f"eps_radps must be > 0, got {design.eps_radps}")
    if not (math.isfinite(design.rho_radps2) and design.rho_radps2 >= 0.0):
        raise ObserverDesignError(f"rho_radps2 must be >= 0, got {design.rho_radps2}")
    if not (math.isfinite(design.eta) and design.eta >= design.p11 * design.rho_radps2 * (1.0 - REL_TOL)):
        raise ObserverDesignError(
            f"eta = {design.eta} is below p11 * rho = {design.p11 * design.rho_radps2} (no robustness)"
        )
    res = check_residuals(design)
    if res["lyapunov"] > REL_TOL:
        raise ObserverDesignError(
            f"Lyapunov residual {res['lyapunov']:.3e} exceeds {REL_TOL:g} (P22 does not solve it)"
        )
    if res["gain"] > REL_TOL:
        expected = ("p11 P22^-1 [-beta, 0]" if design.is_block_diagonal
                    else "(T A T^-1)_21 + p11 P22^-1 [-beta, 0] (with K l1 added)")
        raise ObserverDesignError(f"[l2, l3] differ from {expected} by {res['gain']:.3e} (relative)")
    if res["cross_term"] > REL_TOL:
        raise ObserverDesignError(
            f"cross terms of (A-LC)^T P + P (A-LC) do not cancel: {res['cross_term']:.3e}"
        )
    if res["structure"] > REL_TOL:
        raise ObserverDesignError(
            f"P [1, -K] differs from p11 C^T by {res['structure']:.3e} (relative): the switching term is not "
            "eta P^-1 C^T"
        )
    pmin = float(np.linalg.eigvalsh(design.p_matrix).min())
    if pmin <= 0.0:
        raise ObserverDesignError(f"P is not positive definite (min eigenvalue {pmin:.3e})")
    q = design.q_matrix
    qmin = float(np.linalg.eigvalsh(0.5 * (q + q.T)).min())
    if qmin <= 0.0:
        raise ObserverDesignError(
            f"(A-LC)^T P + P (A-LC) is not negative definite (max eigenvalue {-qmin:.3e})"
        )
    ev = np.linalg.eigvals(design.a_observer)
    if not np.all(ev.real < 0.0):
        raise ObserverDesignError(f"A - LC is not Hurwitz (eigenvalues {np.round(ev, 6).tolist()})")
