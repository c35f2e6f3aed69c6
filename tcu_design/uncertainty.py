"""The uncertainty the observer must reject: ``rho = max |W|`` over the configured ranges (Hahn et al. 2002, Sec. 4).

``W`` = true minus nominal slip dynamics, valid for ``y >= 0`` (the model's ``sgn(y)`` is taken as +1)::

    W = dT_e / I_e - T_v (1/I_v - 1/I_v,nom) + (alpha_nom - alpha) y + (beta_nom - beta) P_c

with ``dT_e`` the engine-torque estimate error [N m], ``T_v = T_t - T_l/(r_t r_f)`` [N m] and the
true ``c, k_c, I_v`` anywhere in their ranges (``I_e`` and ``T_p`` are taken as known). ``W`` is
affine in each of ``dT_e, T_v, 1/I_v, c, k_c, y, P_c`` separately, so ``max |W|`` over the box of
ranges is attained at one of its 2^7 corners: ``rho`` is that exact maximum (the sum of the
per-term maxima is reported beside it; it is never smaller). The actuator monitor
(:mod:`tcu_emulator.diagnosis`) reads the per-term maxima from the stored design.
"""

from __future__ import annotations

import itertools

from tcu_emulator.observer_records import MechanicalNominal, UncertaintyRanges

__all__ = ["worst_case_uncertainty"]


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
