"""What the TCU asks of a pressure estimator: one interface for the robust, Luenberger and Kalman estimators.

The TCU node runs a list of them, each known by its ``name`` (its log column is ``pressure_<name>_bar``, see
``signal_columns``). Every valid cycle it calls ``select(gear)`` (a design per gear: ``GearScheduledObserver``),
once at the start of the estimation ``reset(slip_radps, pressure_bar)``, then ``step(slip_radps, v, f_radps2)``
with the slip y [rad/s], the model input v [%] of this cycle (after the predictor's play operator) and the
known slip-row term f [rad/s^2]; ``step`` returns the pressure estimate [bar]. While the inputs are not valid
the node calls nothing, so an estimator holds its estimate. To add an estimator: give the node one more object
with this interface (``hil.core.observer_setup.build_observers``); neither the node nor the log code changes.

The pure predictor is not one of them: it runs on the TCU's own duty alone (``actuator_model.Predictor``).
"""
from __future__ import annotations

from typing import Protocol


class Estimator(Protocol):
    name: str

    def select(self, gear: int) -> None: ...

    def reset(self, slip_radps: float, pressure_bar: float) -> None: ...

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float: ...
