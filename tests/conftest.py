"""Shared fixtures."""
from __future__ import annotations

import subprocess
import sys

import pytest

NUMBA_PROBE = """
import sys
from numba import njit
njit(lambda x: x + 1.0)(1.0)  # numba's CPU target probes scipy's BLAS/LAPACK (numba.np.linalg.ensure_blas)
print(sorted(m for m in sys.modules if m.split(".")[0] == "scipy"))
"""


@pytest.fixture(scope="session")
def scipy_modules_numba_loads() -> set[str]:
    """The scipy modules a process has once numba has compiled or loaded a kernel, and nothing else has run:
    numba's CPU target imports ``scipy.linalg.cython_blas`` to find a BLAS. The 100 Hz TCU process (numba
    kernels) may have these and no other scipy module."""
    out = subprocess.run([sys.executable, "-c", NUMBA_PROBE], capture_output=True, text=True, check=True, timeout=120)
    return set(eval(out.stdout.strip().splitlines()[-1]))  # a printed list of str
