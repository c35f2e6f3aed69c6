"""The TCU's numeric core as numba kernels: plain float arrays and scalars in, no Python objects.

One source for the compiled and the uncompiled TCU, as the plant's (``plant_sim.kernels``): every function here
is ``@njit(cache=True, error_model="numpy")`` (as the plant's: a division by zero gives inf/NaN compiled instead of
raising; every divisor here is checked or a non-zero constant) and runs as plain Python under ``NUMBA_DISABLE_JIT=1``; tests/test_tcu_kernels.py checks
both against tests/data/tcu_reference.npz, the log of the pure-Python TCU they replaced (bitwise). The classes in
``tcu_emulator`` (``Predictor``, ``RobustObserver``, ``DisturbanceKalman``, ``AdaptiveEstimator``,
``ActuatorMonitor``, ``SlipController``, ``DrivetrainModel``, ``InverseStaticMap``) keep their interface, pack
their constants into arrays once and call these; the node keeps CAN I/O, E2E and plausibility.

- ``predictor``: a bank of identified models run open loop (play, Hammerstein gain, IIR), blended by weights
- ``observer_step``: the robust (boundary-layer) and Luenberger observer's period
- ``kalman_step``: the disturbance-state Kalman filter's period
- ``adaptive_step``: the clutch-gain-adaptive estimator's period (filter, open-loop model, gated RLS)
- ``drivetrain``: the calibrated converter, the known slip-row term and the feedforward pressure
- ``control``: the slip PI, the cascade's pressure loop, the inverse static map, the actuator monitor

Compiled code is cached on disk (numba's ``__pycache__``); ``python -m tcu_emulator.warm_kernels`` compiles
everything once (the Makefile's venv step runs it with the plant's).
"""
from __future__ import annotations

from pathlib import Path

from tcc_can.kernel_cache import drop_stale_kernels

_HERE = Path(__file__).parent
# numba caches each kernel by its own file: one edited kernel file makes every cached kernel of this package stale
drop_stale_kernels(_HERE / "__pycache__", [p.stem for p in _HERE.glob("*.py")], _HERE.glob("*.py"), "kernels")
