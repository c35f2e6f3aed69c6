"""Design of the robust TCC-pressure observer (Hahn et al. 2002, Sec. 4; DESIGN.md section 4).

Model (states in the observer canonical form of the identified actuator, ``y = x1``; the records and the
matrices they derive: :mod:`tcu_emulator.observer_records`)::

    x1' = -alpha x1 - beta (x2 + d v) + f + W      slip y [rad/s]; f [rad/s^2] known from CAN
    x2' = -a1 x2 + x3 + b1 v                       x2 [bar]
    x3' = -a2 x2 + b2 v                            x3 [bar/s]
    P_c = x2 + d v                                 clutch pressure [bar]; v in duty-% units

    alpha = c (1/I_e + 1/I_v) [1/s],   beta = k_c (1/I_e + 1/I_v) [rad/s^2 per bar]

The feed-through ``d`` of the identified actuator puts the known term ``-beta d v`` into the slip
row; it is part of the input vector ``B = [-beta d, b1, b2]``.

Observer (Walcott-Zak type)::

    x^' = A x^ + B v + [f, 0, 0] + L (y - x^1) + eta P^-1 C^T sat((y - x^1) / eps)

Design (``design_observer``, ``options.robust_design = "blockdiag"``, the paper's): ``A22 = [[-a1, 1],
[-a2, 0]]`` Hurwitz; ``A22^T P22 + P22 A22 = -Q22``; ``P = blockdiag(p11, P22)``; ``[l2, l3] = p11 P22^-1
[-beta, 0]`` so that the cross terms of ``(A - LC)^T P + P (A - LC)`` vanish and it equals
``-blockdiag(2 p11 (alpha + l1), Q22)``; ``l1 > -alpha``; ``eta = margin * p11 * rho`` with ``|W| <= rho``
(:mod:`tcu_design.uncertainty`). Then ``P^-1 C^T = e1 / p11``: the switching term acts on the slip row only,
and in the sliding mode (e1 = 0) the pressure error obeys ``e23' = A22 e23``, the predictor's open loop.

``robust_design = "full"`` (Walcott-Zak with a full P): the same construction in the sliding coordinates
``zeta = T e``, ``T = [[1, 0], [K, I]]`` (``zeta1 = e1``, ``zeta23 = e23 + K e1``). There ``A_z = T A T^-1``
has ``A_z22 = A22 - K beta C2`` (Hurwitz for the K of ``sliding_gain_from_trust``), ``A_z12 = [-beta, 0]``;
``P22`` solves the Lyapunov equation of ``A_z22``, ``[l2, l3]_z = A_z21 + p11 P22^-1 [-beta, 0]`` cancels the
cross terms, ``l1 > A_z11 = -alpha + beta k2``, ``L = T^-1 L_z``, ``P = T^T blockdiag(p11, P22) T`` (full),
and ``eta P^-1 C^T = eta/p11 [1, -K]``: the switching term reaches the pressure states, and the sliding-mode
pressure error obeys ``e23' = (A22 - K beta C2) e23 + K W``. The price: W is no longer matched (it enters
``zeta23`` through K), so the guarantee against W is an ultimate bound that grows with K
(:mod:`tcu_design.observer_bounds`); with W = 0 both designs converge exponentially for any eta >= 0.
``(A - LC)^T P + P (A - LC) < 0`` and ``P > 0`` are checked numerically (eigenvalues) on every load.

``options.boundary_layer = "noise"`` sizes eps from the measurement instead of ``eps_radps``:
``eps = slip_resolution/2 + (torque_error_max / I_e) * int |h_e1|``, with ``h_e1`` the impulse response from
the slip row to e1 of ``A - LC`` (eta = 0): the largest slip error the bounded torque-estimate error alone
drives in the linear observer, so the switching term acts only on what that noise cannot explain.
What the design guarantees: :mod:`tcu_design.observer_bounds`. The TCU reads the design from the file
``design_to_dict`` writes, with ``ObserverDesign.from_dict`` (numpy only, the checks re-run).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from tcu_design.observer_bounds import design_report, impulse_peak_gain, plain_report
from tcu_design.uncertainty import worst_case_uncertainty
from tcu_emulator.observer_records import (
    ActuatorTF,
    MechanicalNominal,
    ObserverDesign,
    ObserverDesignError,
    ObserverOptions,
    UncertaintyRanges,
    check_hurwitz_a22,
    sliding_gain_from_trust,
    verify_design,
)

__all__ = ["clutch_gain_nm_per_bar", "design_observer", "design_to_dict"]

PA_PER_BAR = 1.0e5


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


def design_observer(
    actuator: ActuatorTF,
    mech: MechanicalNominal,
    uncertainty: UncertaintyRanges,
    options: ObserverOptions | None = None,
) -> ObserverDesign:
    """Design the robust observer (module docstring) and verify it; raises ObserverDesignError."""
    options = options or ObserverOptions()
    check_hurwitz_a22(actuator)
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
    full = options.robust_design == "full"
    k23 = (sliding_gain_from_trust(actuator, beta, options.dc_trust, options.band_gain_per_s) if full
           else (0.0, 0.0))
    l1 = float(options.l1_per_s)
    if not l1 > -alpha:
        raise ObserverDesignError(f"options.l1_per_s = {l1} must exceed -alpha = {-alpha}")
    l1 += options.band_gain_per_s if full else 0.0  # the same margin over A_z11 = -alpha + beta k2
    q22 = _q22_matrix(options.q22, actuator.a2)
    a_nom = np.array([[-alpha, -beta, 0.0], [0.0, -actuator.a1, 1.0], [0.0, -actuator.a2, 0.0]])
    a_z = a_nom.copy()
    if full:
        t = np.eye(3)
        t[1:, 0] = k23
        a_z = t @ a_nom @ np.linalg.inv(t)
        ev22 = np.linalg.eigvals(a_z[1:, 1:])
        if not np.all(ev22.real < 0.0):
            raise ObserverDesignError(f"sliding-mode pressure dynamics A22 - K beta C2 are not Hurwitz "
                                      f"(K = {list(k23)}, eigenvalues {np.round(ev22, 6).tolist()})")
    else:
        a_z[1:, 1:] = a22
    p22 = solve_continuous_lyapunov(a_z[1:, 1:].T, -q22)
    p22 = 0.5 * (p22 + p22.T)
    p11 = float(options.p11) if options.p11 is not None else 10.0 / beta**2
    l23 = a_z[1:, 0] + p11 * np.linalg.solve(p22, a_z[0, 1:]) - np.array(k23) * l1
    rho, terms = worst_case_uncertainty(mech, uncertainty)
    eta = options.eta_margin * p11 * rho
    gain_l = (l1, float(l23[0]), float(l23[1]))
    eps = float(options.eps_radps)
    if options.boundary_layer == "noise":
        a_lin = a_nom.copy()  # A - LC: the linear (eta = 0) observer's error dynamics
        a_lin[:, 0] -= np.array(gain_l)
        torque_radps2 = uncertainty.torque_error_max_nm / mech.inertia_engine_kgm2
        eps = 0.5 * options.slip_resolution_radps + torque_radps2 * impulse_peak_gain(a_lin, 0)
        if not eps > 0.0:
            raise ObserverDesignError(f"boundary layer sized from the noise is {eps} rad/s: needs a slip "
                                      "resolution or a torque-error bound above 0")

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
        gain_l=gain_l,
        eta=float(eta),
        eps_radps=eps,
        rho_radps2=float(rho),
        rho_terms=terms,
        sliding_gain=(float(k23[0]), float(k23[1])),
    )
    verify_design(design)
    return design


def design_to_dict(design: ObserverDesign) -> dict[str, Any]:
    """The design-file mapping of one design: ``ObserverDesign.to_dict`` plus the derived ``report``."""
    return {**design.to_dict(), "report": plain_report(design_report(design))}
