"""The rig's pressure transducer: what a test rig's sensor on the TCC apply line gives, not the truth.

Signal chain, per plant step and per published sample::

    P_c (bar, true, at the plant step) --> first-order lag (tau: transducer, snubber, hose)
        --> sampled every bench frame (10 ms) --> + white Gaussian noise (sigma) --> quantiser (step q)

The lag runs at the plant step (``track``, 1 kHz), so the plant's own PWM ripple (the actuator option
``pwm_ripple``) reaches the sensor filtered by it, as on a rig; ``sample`` draws the noise and quantises.
Quantisation is mid-tread: ``q * floor(x / q + 1/2)`` (0 bar is a level). ``noise_sigma_bar = 0``,
``quantisation_step_bar = 0`` and ``lag_time_constant_s = 0`` each switch their part off; all three off
gives the true pressure at the sample time. The noise comes from its own seeded generator: the sensor
never changes the plant's trajectory, and the same seed gives the same samples.

Default values (guesses, stated as such): a 0-10 bar piezoresistive transducer of +-0.5 % full-scale class
read by a 10-bit converter (10 bar / 1024 = 9.8 mbar, rounded to 10 mbar), noise 10 mbar RMS, and a 2 ms
time constant for the transducer with its snubber and hose (bare transducers respond in well under 1 ms).
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field


@dataclass(frozen=True)
class PressureSensorParams:
    """The bench's pressure transducer (``plant_node: pressure_sensor:``); units in the names.

    ``publish``: the plant sends the sensed pressure on ``BENCH_PressureSensor`` every period (with the
    bench frame only; the TCU never receives it).
    """

    publish: bool = True
    noise_sigma_bar: float = field(default=0.01, metadata={"min": 0.0, "max": 1.0})  # white, Gaussian (guess)
    quantisation_step_bar: float = field(default=0.01, metadata={"min": 0.0, "max": 1.0})  # 10-bit / 10 bar
    lag_time_constant_s: float = field(default=0.002, metadata={"min": 0.0, "max": 0.1})  # first order (guess)
    seed: int = 1


def quantised_bar(pressure_bar: float, step_bar: float) -> float:
    """``pressure_bar`` on the mid-tread grid of ``step_bar`` (bar); unchanged for ``step_bar = 0``."""
    if step_bar <= 0.0:
        return pressure_bar
    return step_bar * math.floor(pressure_bar / step_bar + 0.5)


class PressureSensor:
    """The transducer's state: ``track(p)`` once per plant step of ``step_s`` (s), ``sample()`` per frame."""

    def __init__(self, params: PressureSensorParams, step_s: float, initial_pressure_bar: float):
        self.params = params
        tau = params.lag_time_constant_s
        # exact discretisation of tau y' = p - y with p held over the step
        self.lag_gain = 1.0 if tau <= 0.0 else 1.0 - math.exp(-step_s / tau)
        self.lagged_bar = float(initial_pressure_bar)
        self._rng = random.Random(params.seed)

    @property
    def has_lag(self) -> bool:
        return self.lag_gain < 1.0

    def track(self, pressure_bar: float) -> None:
        """Advance the lag one plant step with the true pressure at the step's end (bar)."""
        if self.lag_gain == 1.0:
            self.lagged_bar = pressure_bar
        else:
            self.lagged_bar += self.lag_gain * (pressure_bar - self.lagged_bar)

    def sample(self) -> float:
        """The sensed pressure now (bar): lagged, plus one new noise draw, quantised."""
        p = self.params
        noise = self._rng.gauss(0.0, p.noise_sigma_bar) if p.noise_sigma_bar > 0.0 else 0.0
        return quantised_bar(self.lagged_bar + noise, p.quantisation_step_bar)
