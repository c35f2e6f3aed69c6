"""Order reduction of the ARX model: state space, Gramians, balanced truncation (paper Sec. 3).

Why band-limited Gramians for the reduction: the excitation holds no energy above ``band_hz`` (10 Hz,
Nyquist 50 Hz), so what an ARX(10,10) does there is not determined by the data; its spurious
out-of-band modes can carry large *ordinary* Hankel singular values and push the excited 5 Hz mode
out of an order-2 truncation. The Gramians used for the truncation are therefore the frequency-limited
ones (Gawronski & Juang), integrated over the excited band only,

    Wc = 1/(2 pi) int_{-W}^{W} F F^H dθ,   F(θ) = (e^{jθ} I - A)^{-1} B,   W = 2 pi band_hz dt_s
    Wo = 1/(2 pi) int_{-W}^{W} G^H G dθ,   G(θ) = C (e^{jθ} I - A)^{-1},

computed by adaptive quadrature (for ``W = pi`` they equal the Lyapunov Gramians, which a test checks),
followed by square-root balancing and truncation. The ordinary Hankel singular values of the full model
are reported too (the paper's), and the reduced model's frequency response is checked against the full
one in ``0..check_hz`` (6 Hz, paper Fig. 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.signal
from numpy.typing import ArrayLike

from tcu_design.identification.responses import max_relative_response_error
from tcu_design.identification.structures import ArxModel, is_stable


def ss_from_tf(b: ArrayLike, a: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Controllable canonical realisation ``(A, B, C, D)`` of ``B(q)/A(q)`` (module conventions)."""
    av = np.asarray(a, dtype=float)
    bv = np.asarray(b, dtype=float)
    n = max(av.size, bv.size) - 1
    a0 = av[0]
    av = np.concatenate([av, np.zeros(n + 1 - av.size)]) / a0
    bv = np.concatenate([bv, np.zeros(n + 1 - bv.size)]) / a0
    d = bv[0]
    c = bv[1:] - d * av[1:]
    am = np.zeros((n, n))
    am[0, :] = -av[1:]
    am[1:, :-1] = np.eye(n - 1)
    bm = np.zeros((n, 1))
    bm[0, 0] = 1.0
    return am, bm, c.reshape(1, n), np.array([[d]])


def discrete_gramians(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Controllability and observability Gramians of a stable discrete system (Lyapunov equations)."""
    wc = scipy.linalg.solve_discrete_lyapunov(a, b @ b.T)
    wo = scipy.linalg.solve_discrete_lyapunov(a.T, c.T @ c)
    return (wc + wc.T) / 2.0, (wo + wo.T) / 2.0


def band_limited_gramians(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, band_rad: float, epsrel: float = 1e-10
) -> tuple[np.ndarray, np.ndarray]:
    """Frequency-limited Gramians over ``|θ| <= band_rad`` (rad/sample, ``<= pi``); see module docstring.

    ``Wc = (1/pi) Re int_0^W F F^H dθ``, ``Wo = (1/pi) Re int_0^W G^H G dθ`` by adaptive Gauss-Kronrod
    quadrature (``scipy.integrate.quad_vec``) with breakpoints at the pole angles. Needs no pole on the
    unit circle inside the band; stability is not required.
    """
    if not 0.0 < band_rad <= math.pi:
        raise ValueError(f"band_rad must be in (0, pi], got {band_rad}")
    n = a.shape[0]
    eye = np.eye(n)

    def integrand(theta: float) -> np.ndarray:
        x = np.linalg.inv(np.exp(1j * theta) * eye - a)
        f = x @ b
        g = c @ x
        return np.concatenate([(f @ f.conj().T).real.ravel(), (g.conj().T @ g).real.ravel()])

    ang = np.abs(np.angle(np.linalg.eigvals(a)))
    pts = sorted(set(float(t) for t in ang if 1e-9 < t < band_rad - 1e-9))
    res, _ = scipy.integrate.quad_vec(
        integrand, 0.0, band_rad, epsrel=epsrel, points=pts or None, limit=20000
    )
    wc = res[: n * n].reshape(n, n) / math.pi
    wo = res[n * n :].reshape(n, n) / math.pi
    return (wc + wc.T) / 2.0, (wo + wo.T) / 2.0


def _psd_factor(w: np.ndarray) -> np.ndarray:
    """``L`` with ``W = L L^T`` for a symmetric positive semidefinite ``W`` (eigen-decomposition)."""
    lam, vec = np.linalg.eigh((w + w.T) / 2.0)
    return vec * np.sqrt(np.clip(lam, 0.0, None))


def hankel_singular_values(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, band_rad: float | None = None
) -> np.ndarray:
    """Hankel singular values, descending (``sqrt(eig(Wc Wo))`` via the square-root factors).

    ``band_rad=None``: ordinary discrete Gramians (stable systems only); else band-limited Gramians.
    """
    wc, wo = discrete_gramians(a, b, c) if band_rad is None else band_limited_gramians(a, b, c, band_rad)
    return np.linalg.svd(_psd_factor(wo).T @ _psd_factor(wc), compute_uv=False)


def balanced_truncation(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, order: int, band_rad: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Square-root balanced truncation of a discrete system to ``order`` states.

    ``band_rad=None`` uses the ordinary Gramians, otherwise the band-limited ones. With
    ``Wc = Lc Lc^T``, ``Wo = Lo Lo^T`` and ``Lo^T Lc = U S V^T``: ``T = Lc V_r S_r^-1/2``,
    ``T^-1 = S_r^-1/2 U_r^T Lo^T``; returns ``(Ar, Br, Cr, Dr, singular_values)`` (``D`` unchanged).
    """
    wc, wo = discrete_gramians(a, b, c) if band_rad is None else band_limited_gramians(a, b, c, band_rad)
    lc, lo = _psd_factor(wc), _psd_factor(wo)
    u, s, vt = np.linalg.svd(lo.T @ lc)
    if order < 1 or order > a.shape[0]:
        raise ValueError(f"balanced_truncation: order must be 1..{a.shape[0]}, got {order}")
    if s[order - 1] <= 1e-14 * s[0]:
        raise ValueError(f"balanced_truncation: system has fewer than {order} significant states")
    root = 1.0 / np.sqrt(s[:order])
    t = (lc @ vt[:order].T) * root
    ti = (u[:, :order].T @ lo.T) * root[:, None]
    return ti @ a @ t, ti @ b, c @ t, np.array(d, dtype=float), s


def second_order_characteristics(a: ArrayLike, dt_s: float) -> tuple[float, float]:
    """Natural frequency in Hz and damping ratio of a 2nd-order discrete ``A(q) = 1 + a1 q^-1 + a2 q^-2``.

    Poles mapped exactly, ``s = ln(z) / dt``; ``wn = sqrt(s1 s2)``, ``zeta = -(s1 + s2) / (2 wn)`` (also
    for two real poles, where ``zeta > 1``).
    """
    z = np.roots(np.asarray(a, dtype=float))
    if z.size != 2:
        raise ValueError("second_order_characteristics: need a 2nd-order A polynomial")
    s = np.log(z.astype(complex)) / dt_s
    wn = math.sqrt(abs(complex(s[0] * s[1])))
    zeta = float(-(s[0] + s[1]).real / (2.0 * wn)) if wn > 0 else 1.0
    return wn / (2.0 * math.pi), zeta


@dataclass(frozen=True, eq=False)
class ReducedModel:
    """Reduced-order model of an ARX and how it was obtained.

    ``model``: the reduced :class:`ArxModel` (``a``, ``b`` of length ``order + 1``; ``b0`` = the full
    model's ``b0``, 0 for Eq. 2). ``hankel_singular_values``: ordinary ones of the full model (NaN when the
    full model is unstable); ``band_singular_values``: the band-limited ones that drove the truncation.
    ``in_band_max_rel_error``: ``max |G_r - G| / max |G|`` over ``0..check_hz``.
    """

    model: ArxModel
    hankel_singular_values: np.ndarray
    band_singular_values: np.ndarray
    band_hz: float
    method: str
    natural_frequency_hz: float
    damping: float
    check_hz: float
    in_band_max_rel_error: float
    notes: tuple[str, ...] = ()


def _ss_to_tf(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    num, den = scipy.signal.ss2tf(a, b, c, d)
    return np.real(den), np.real(num[0])


def reduce_arx(
    model: ArxModel, order: int = 2, band_hz: float | None = 10.0, check_hz: float = 6.0
) -> ReducedModel:
    """Balanced truncation of an ARX to ``order`` with Gramians limited to ``0..band_hz`` (module docstring).

    ``band_hz=None`` (or at/above Nyquist) uses the ordinary Gramians. Should the band-limited
    truncation come out unstable (frequency-limited truncation does not guarantee stability), the
    ordinary truncation is used instead and a note says so.
    """
    am, bm, cm, dm = ss_from_tf(model.b, model.a)
    dt = model.dt_s
    nyq_hz = 0.5 / dt
    notes: list[str] = []
    try:
        hsv = hankel_singular_values(am, bm, cm) if is_stable(model.a) else np.full(am.shape[0], np.nan)
    except (np.linalg.LinAlgError, ValueError):
        hsv = np.full(am.shape[0], np.nan)
    if not is_stable(model.a):
        notes.append("full-order model unstable: ordinary Hankel singular values undefined (NaN)")
    if band_hz is None or band_hz >= nyq_hz:
        band_rad, method, eff_band = None, "balanced truncation (ordinary Gramians)", nyq_hz
    else:
        band_rad = 2.0 * math.pi * band_hz * dt
        method = f"balanced truncation with band-limited Gramians (0-{band_hz:g} Hz)"
        eff_band = float(band_hz)
    ar, br, cr, dr, sv = balanced_truncation(am, bm, cm, dm, order, band_rad)
    den, num = _ss_to_tf(ar, br, cr, dr)
    if not is_stable(den) and band_rad is not None and is_stable(model.a):
        ar, br, cr, dr, _ = balanced_truncation(am, bm, cm, dm, order, None)
        den, num = _ss_to_tf(ar, br, cr, dr)
        method = "balanced truncation (ordinary Gramians; band-limited result was unstable)"
        notes.append("band-limited truncation unstable, fell back to ordinary balanced truncation")
    reduced = ArxModel(a=den / den[0], b=num / den[0], u_offset_pct=model.u_offset_pct, dt_s=dt)
    if order == 2:
        wn_hz, zeta = second_order_characteristics(reduced.a, dt)
    else:
        wn_hz, zeta = math.nan, math.nan
    err = max_relative_response_error(model, reduced, min(check_hz, nyq_hz))
    return ReducedModel(
        model=reduced,
        hankel_singular_values=hsv,
        band_singular_values=sv,
        band_hz=eff_band,
        method=method,
        natural_frequency_hz=wn_hz,
        damping=zeta,
        check_hz=float(check_hz),
        in_band_max_rel_error=err,
        notes=tuple(notes),
    )
