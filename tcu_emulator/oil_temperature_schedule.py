"""The actuator model scheduled by the transmission oil temperature (from ``PT_TransStatus`` on CAN).

Oil viscosity changes the valve's gain, dead band and time constants (the plant's ``hot_oil`` at 120 degC: 8.5 Hz
and 0.16 bar low at 70 % duty; ``cold_oil`` at 20 degC: 3.2 Hz and 0.10 bar high), so one model identified at
80 degC is wrong at the other temperatures. ``hil identify --oil-temps-degC 20,80,120`` identifies the actuator
at each temperature and writes one model file: the top level is the model at the reference temperature (the one
the observers are designed on, loadable by ``actuator_model.load_actuator_model`` as any model file), and the
key ``oil_temperature_schedule`` holds ``reference_oil_temp_degC`` and ``points``, one full model per temperature
(``oil_temp_degC`` + the model file's keys, its residuals under ``metrics``), temperatures increasing.

The rule (:class:`ScheduledPredictor`): every point's own predictor runs on the TCU's duty, all the time; the
scheduled prediction is their outputs interpolated linearly in temperature between the two neighbouring points,
clamped at the ends. Interpolating outputs, not polynomial coefficients: two points' ``phi`` may differ in degree
and clip range, and a blend of stable models' outputs is stable for any temperature history, while interpolated
denominators need not be; every point keeps its own consistent state, so a temperature change (a warm-up) moves
the prediction without a bump. At a scheduling point the prediction is exactly that point's model.

The observers keep their design on the reference model (DESIGN.md §4); they get the input ``v`` that makes the
reference model's static pressure equal the scheduled one (each point's ``v`` times its static gain over the
reference's, blended), so their actuator model has the scheduled model's steady state and the reference's
dynamics. Every point's predictor runs in one bank (``predictor_bank``, a numba kernel): the 100 Hz TCU process.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from tcu_emulator.actuator_model import IdentifiedActuator, actuator_from_dict, model_point
from tcu_emulator.predictor_bank import BankPredictor, PredictorBank

SCHEDULE_KEY = "oil_temperature_schedule"
# the plant's default oil temperature, at which a model file without a schedule was identified (degC)
DEFAULT_REFERENCE_OIL_TEMP_DEGC = 80.0


@dataclass(frozen=True)
class OilTemperatureSchedule:
    """Identified models at increasing oil temperatures (degC); ``reference_oil_temp_degC``: the fallback
    temperature without a fresh plausible frame, the one the top-level model of the file was identified at."""

    temps_degC: tuple[float, ...]
    models: tuple[IdentifiedActuator, ...]
    reference_oil_temp_degC: float

    def weights(self, oil_temp_degC: float) -> tuple[int, float]:
        """``(i, w)``: the prediction is ``(1 - w)`` of point ``i`` plus ``w`` of point ``i + 1`` (clamped at the
        ends: ``w`` 0 at or below the first point, the last point alone at or above the last)."""
        temps = self.temps_degC
        if len(temps) == 1 or oil_temp_degC <= temps[0]:
            return 0, 0.0
        if oil_temp_degC >= temps[-1]:
            return len(temps) - 2, 1.0
        i = 0
        while oil_temp_degC > temps[i + 1]:
            i += 1
        return i, (oil_temp_degC - temps[i]) / (temps[i + 1] - temps[i])


def schedule_from_dict(data: Any, source: str = "<memory>") -> OilTemperatureSchedule | None:
    """The schedule of a parsed model file (``ValueError`` naming the key for a malformed one); None if the file
    has none."""
    if not isinstance(data, Mapping) or SCHEDULE_KEY not in data:
        return None
    node = data[SCHEDULE_KEY]
    if not isinstance(node, Mapping) or not isinstance(node.get("points"), list) or not node["points"]:
        raise ValueError(f"{source}: key '{SCHEDULE_KEY}' needs 'points', a non-empty list of models")
    reference = node.get("reference_oil_temp_degC")
    if isinstance(reference, bool) or not isinstance(reference, (int, float)) or not math.isfinite(reference):
        raise ValueError(f"{source}: key '{SCHEDULE_KEY}.reference_oil_temp_degC' must be a finite number")
    temps: list[float] = []
    models: list[IdentifiedActuator] = []
    for k, point in enumerate(node["points"]):
        key = f"{SCHEDULE_KEY}.points[{k}]"
        temp = point.get("oil_temp_degC") if isinstance(point, Mapping) else None
        if isinstance(temp, bool) or not isinstance(temp, (int, float)) or not math.isfinite(temp):
            raise ValueError(f"{source}: key '{key}.oil_temp_degC' must be a finite number")
        if temps and not temp > temps[-1]:
            raise ValueError(f"{source}: key '{key}.oil_temp_degC' must increase ({temp:g} after {temps[-1]:g})")
        model = actuator_from_dict(point, source=f"{source}: {key}")
        if models and (model.sample_time_s, model.u_offset_pct) != (models[0].sample_time_s, models[0].u_offset_pct):
            raise ValueError(f"{source}: key '{key}': sample_time_s and arx.u_offset_pct must equal the first point's")
        temps.append(float(temp))
        models.append(model)
    return OilTemperatureSchedule(tuple(temps), tuple(models), float(reference))


def load_oil_temperature_schedule(path: str | Path) -> OilTemperatureSchedule | None:
    """The schedule of model file ``path`` (None if it has none); a file the TCU could not load raises as
    ``actuator_model.load_actuator_model`` does."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"{p}: cannot read model file: {exc}") from exc
    return schedule_from_dict(data, source=str(p))


def _static_gain(model: IdentifiedActuator, which: str) -> float:
    b, a = model.discrete(which)
    return math.fsum(b) / math.fsum(a)


class ScheduledPredictor(BankPredictor):
    """The pure predictor of a scheduled model: :class:`actuator_model.Predictor`'s interface (``reset``, ``step``,
    ``input_v``, ``dt_s``) plus ``set_oil_temp_degC`` and ``static_pressure_bar``; ``reset`` and ``step`` run every
    point's predictor (``reset(None, duty)``: each in its own steady state at the duty) and give the blend.

    ``reference``: the model the observers are designed on; ``input_v`` is the input of its linear part that
    gives the scheduled static pressure (module doc). Starts at the schedule's reference temperature.
    """

    def __init__(self, schedule: OilTemperatureSchedule, reference: IdentifiedActuator,
                 which: str = "hammerstein") -> None:
        reference_gain = _static_gain(reference, which)
        if reference_gain == 0.0:
            raise ValueError("the reference model's static gain is 0: the observers' input cannot be scaled")
        super().__init__(PredictorBank([model_point(m, which) for m in schedule.models],
                                       [_static_gain(m, which) / reference_gain for m in schedule.models]),
                         reference.sample_time_s)
        self.schedule = schedule
        self.which = which
        self.oil_temp_degC = math.nan
        self.set_oil_temp_degC(schedule.reference_oil_temp_degC)

    def set_oil_temp_degC(self, oil_temp_degC: float) -> bool:
        """Schedule by ``oil_temp_degC`` (degC) from now on; True if that changed the weights."""
        if oil_temp_degC == self.oil_temp_degC:
            return False
        self.oil_temp_degC = oil_temp_degC
        weights = self.schedule.weights(oil_temp_degC)
        changed = weights != self._bank.weights
        self._bank.set_weights(*weights)
        return changed

    def static_pressure_bar(self, duty_pct: float) -> float:
        """The scheduled model's steady-state pressure (bar) for a constant duty (%), at the current temperature."""
        models, which = self.schedule.models, self.which
        i, w = self._bank.weights
        p = models[i].static_pressure_bar(duty_pct, which)
        return p if w == 0.0 else (1.0 - w) * p + w * models[i + 1].static_pressure_bar(duty_pct, which)
