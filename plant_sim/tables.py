"""1-D lookup tables: linear interpolation, held constant outside the grid.

The kernels (``plant_sim.kernels.interpolation``) are the one implementation; this module names them for
the plant's Python classes. Tables are float64 arrays (numba compiles one version per argument type, so
pass arrays, not tuples).
"""
from __future__ import annotations

from .kernels.interpolation import interp_clamped, table_lookup

__all__ = ["interp_clamped", "table_lookup"]
