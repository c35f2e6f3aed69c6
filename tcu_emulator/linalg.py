"""Small dense linear algebra the runtime needs, numpy only (no scipy in the 100 Hz TCU process)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["expm"]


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
