"""Plausibility of the TCU's CAN inputs: a frame that passed E2E is used only if a car can have its values.

E2E proves a frame came whole from a sender with the right data ID; it cannot tell a sender whose application
computes nonsense, or a stranger that learned the CRC and counter. Each received ``PT_Speeds`` and
``PT_EngineTorque`` frame is checked here before the TCU uses it (``codec.FrameReceiver``'s ``plausibility``;
a failed check rejects the frame as ``plausibility``, an E2E ERROR, so the supervision goes INVALID and the TCU
to its fail-safe as for corrupted frames):

- DBC ranges and value tables (``tcc_can.plausibility.DbcRanges``);
- physics: gear 1..number of gears of the calibration, throttle 0-100 %, speeds >= 0 (the DBC's unsigned
  signals) and at most the limits below, engine torque inside the engine's envelope (the full-load curve,
  with the idle governor's reserve below idle, plus a margin above it; the drag torque minus the margin
  below 0);
- consistency: SlipSpeed = EngineSpeed - TurbineSpeed within the three signals' CAN resolutions summed
  (0.1 + 0.25 + 0.25 = 0.6 rpm: each is rounded or truncated to its step when sent);
- the transmission oil temperature (``PT_TransStatus``): inside ``oil_temp_min_degC`` .. ``oil_temp_max_degC``
  (-40..150 degC: an automatic transmission fluid's operating range; the signal encodes up to 215 degC);
- rate: the engine speed changes by at most ``engine_speed_rate_max_rpm_per_s`` times the time since the last
  accepted frame (the TCU's cycles, at least one), so a jump no engine can make is refused.

Measured on the bench's plant (every scenario file, tip-in/out at full throttle in 1st and 4th, a stall
start, coast on -30 %): speeds frames agree with engine - turbine within 0.25 rpm, the engine speed changes by
at most 53 rpm per 10 ms cycle (5,300 rpm/s, the clutch opened in fail-safe), the torque estimate exceeds
the envelope's curve by 0 N m (by the estimate's own error with ``torque_error``: 10 N m), and is at least
-18.5 N m (coasting at 6,300 rpm). The limits below hold those with a margin of 2x or more.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field

from tcc_can import messages
from tcc_can.plausibility import DbcRanges

# The 2.0 L engine's full-load curve as the TCU's calibration knows it (engine supplier's data, the same
# curve as the plant's), with the idle governor's torque reserve below idle: at most 60 N m more up to
# 600 rpm (it adds 0.4 N m/rpm below 750 rpm, capped at 60 N m).
FULL_LOAD_SPEED_RPM = (0.0, 600.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 4500.0, 5000.0, 5500.0,
                       6000.0, 6500.0)
FULL_LOAD_TORQUE_NM = (60.0, 155.0, 130.0, 150.0, 160.0, 168.0, 175.0, 180.0, 183.0, 180.0, 174.0, 165.0, 150.0,
                       120.0)


@dataclass(frozen=True)
class InputPlausibilityLimits:
    """What a car can have, in the TCU's calibration (config ``tcu: plausibility:``)."""

    engine_speed_max_rpm: float = field(default=8000.0, metadata={"min": 1000.0, "max": 16000.0})  # redline 6500
    turbine_speed_max_rpm: float = field(default=8000.0, metadata={"min": 1000.0, "max": 16000.0})
    vehicle_speed_max_kph: float = field(default=260.0, metadata={"min": 10.0, "max": 600.0})
    # a 2.0 L engine revs freely at ~ full-load torque / inertia = 183 N m / 0.2 kg m^2 ~ 8,700 rpm/s
    engine_speed_rate_max_rpm_per_s: float = field(default=20000.0, metadata={"min": 100.0, "max": 1.0e6})
    engine_full_load_speed_rpm: tuple[float, ...] = FULL_LOAD_SPEED_RPM
    engine_full_load_torque_nm: tuple[float, ...] = FULL_LOAD_TORQUE_NM
    # the engine's friction at its redline: the most negative torque it gives (coast), N m, as a positive number
    engine_drag_torque_nm: float = field(default=25.0, metadata={"min": 0.0, "max": 500.0})
    # on the estimate, beyond the envelope: its error (observer.torque_error_max_nm, 10 N m) and the torque lag
    engine_torque_margin_nm: float = field(default=30.0, metadata={"min": 0.0, "max": 1000.0})
    # the transmission oil (sump): cold start at -40 degC; above 150 degC the fluid is beyond its rating
    oil_temp_min_degC: float = field(default=-40.0, metadata={"min": -40.0, "max": 215.0})
    oil_temp_max_degC: float = field(default=150.0, metadata={"min": -40.0, "max": 215.0})

    def problems(self) -> list[str]:
        """What makes these limits unusable (empty if none)."""
        speeds, torques = self.engine_full_load_speed_rpm, self.engine_full_load_torque_nm
        if len(speeds) != len(torques) or len(speeds) < 2:
            return ["engine_full_load_speed_rpm and engine_full_load_torque_nm need equal lengths, at least 2"]
        if any(b <= a for a, b in zip(speeds, speeds[1:])):
            return ["engine_full_load_speed_rpm must increase"]
        if not self.oil_temp_min_degC < self.oil_temp_max_degC:
            return ["oil_temp_min_degC must be below oil_temp_max_degC"]
        return []


class InputPlausibility:
    """``problem(name, values)`` for the TCU's ``FrameReceiver``: None if the decoded frame is plausible, else
    one line saying why not. ``last``: the TCU's latest accepted inputs (``node.CanInputs``: ``engine_speed_rpm``
    and ``speeds_age_cycles``, the TCU cycles since that frame), against which the rate is checked."""

    def __init__(self, limits: InputPlausibilityLimits, codec, n_gears: int, cycle_s: float, last):
        problems = limits.problems()
        if problems:
            raise ValueError(f"tcu.plausibility: {problems[0]}")
        self.limits = limits
        self.n_gears = n_gears
        self.last = last
        self._dbc = DbcRanges([codec.spec(messages.SPEEDS), codec.spec(messages.ENGINE_TORQUE),
                               codec.spec(messages.TRANS_STATUS), codec.spec(messages.BENCH_CONTROL)])
        speeds = codec.spec(messages.SPEEDS).message
        self.slip_tolerance_rpm = sum(speeds.get_signal_by_name(s).scale
                                      for s in ("SlipSpeed", "EngineSpeed", "TurbineSpeed"))
        self.engine_step_max_rpm = limits.engine_speed_rate_max_rpm_per_s * cycle_s  # per TCU cycle
        self._curve_n = list(limits.engine_full_load_speed_rpm)
        self._curve_t = list(limits.engine_full_load_torque_nm)
        self._curve_max = max(self._curve_t)

    @property
    def dbc_ranges(self) -> DbcRanges:
        """The DBC range and value-table checks run before the physical ones."""
        return self._dbc

    @property
    def full_load_curve(self) -> tuple[list[float], list[float], float]:
        """The envelope's curve: engine speeds (rpm), torques (N m), and its maximum (N m)."""
        return self._curve_n, self._curve_t, self._curve_max

    def full_load_torque_nm(self, engine_speed_rpm: float) -> float:
        """The envelope's curve at ``engine_speed_rpm`` (linear, held beyond the table's ends)."""
        n, t = self._curve_n, self._curve_t
        if engine_speed_rpm <= n[0]:
            return t[0]
        if engine_speed_rpm >= n[-1]:
            return t[-1]
        i = bisect.bisect_right(n, engine_speed_rpm)
        f = (engine_speed_rpm - n[i - 1]) / (n[i] - n[i - 1])
        return t[i - 1] + f * (t[i] - t[i - 1])

    def problem(self, name: str, values: dict) -> str | None:
        if name == messages.SPEEDS:
            return self._dbc.problem(name, values) or self._speeds_problem(values)
        if name == messages.ENGINE_TORQUE:
            return self._dbc.problem(name, values) or self._torque_problem(values)
        if name == messages.TRANS_STATUS:
            return self._dbc.problem(name, values) or self._oil_temp_problem(values)
        if name == messages.BENCH_CONTROL:  # an override must be a value the DBC allows (a target slip in range)
            return self._dbc.problem(name, values)
        return None  # the bench frame: logged only

    def _speeds_problem(self, values: dict) -> str | None:
        lim = self.limits
        engine, turbine, slip = values["EngineSpeed"], values["TurbineSpeed"], values["SlipSpeed"]
        if engine > lim.engine_speed_max_rpm:
            return f"EngineSpeed {engine:g} rpm above {lim.engine_speed_max_rpm:g} rpm"
        if turbine > lim.turbine_speed_max_rpm:
            return f"TurbineSpeed {turbine:g} rpm above {lim.turbine_speed_max_rpm:g} rpm"
        if abs(slip - (engine - turbine)) > self.slip_tolerance_rpm:
            return (f"SlipSpeed {slip:g} rpm is not EngineSpeed - TurbineSpeed = {engine - turbine:g} rpm "
                    f"(within {self.slip_tolerance_rpm:g} rpm)")
        last = self.last
        step_max = self.engine_step_max_rpm * max(last.speeds_age_cycles, 1)
        if abs(engine - last.engine_speed_rpm) > step_max:
            return (f"EngineSpeed {engine:g} rpm after {last.engine_speed_rpm:g} rpm {max(last.speeds_age_cycles, 1)} "
                    f"cycle(s) before: faster than {lim.engine_speed_rate_max_rpm_per_s:g} rpm/s")
        return None

    def _oil_temp_problem(self, values: dict) -> str | None:
        lim, temp = self.limits, values["TransOilTemp"]
        if not lim.oil_temp_min_degC <= temp <= lim.oil_temp_max_degC:
            return f"TransOilTemp {temp:g} degC outside [{lim.oil_temp_min_degC:g}, {lim.oil_temp_max_degC:g}] degC"
        return None

    def _torque_problem(self, values: dict) -> str | None:
        lim = self.limits
        gear, throttle = values["Gear"], values["ThrottlePos"]
        if not 1 <= gear <= self.n_gears:
            return f"Gear {gear:g} outside 1..{self.n_gears}"
        if throttle > 100.0:
            return f"ThrottlePos {throttle:g} % above 100 %"
        if values["VehicleSpeed"] > lim.vehicle_speed_max_kph:
            return f"VehicleSpeed {values['VehicleSpeed']:g} km/h above {lim.vehicle_speed_max_kph:g} km/h"
        torque = values["EngineTorqueEst"]
        # the envelope at the engine speed of a speeds frame accepted in this cycle (the plant sends it just
        # before), else at its most (the speed is not known now)
        last = self.last
        curve = self.full_load_torque_nm(last.engine_speed_rpm) if last.speeds_age_cycles == 0 else self._curve_max
        high = curve + lim.engine_torque_margin_nm
        low = -(lim.engine_drag_torque_nm + lim.engine_torque_margin_nm)
        if not low <= torque <= high:
            at = f"{last.engine_speed_rpm:g} rpm" if last.speeds_age_cycles == 0 else "an unknown engine speed"
            return f"EngineTorqueEst {torque:g} N m outside [{low:g}, {high:g}] N m at {at}"
        return None
