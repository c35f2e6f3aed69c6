"""The TCU's log (``signals.csv``): one row per 100 Hz cycle, its columns named once here, with units.

The columns are fixed except the estimates: one ``pressure_<name>_bar`` column per estimator, named after
it. The estimates that the ``TCU_Observer`` frame carries (the robust observer ``est``, the pure predictor
``pred``, the Luenberger observer ``luen``) have their columns in the frame's block, always present (the
value the frame carries: ``est`` falls back to the predictor, ``luen`` is 0 without that estimator); every
other estimator's column follows ``late``, in the order the TCU was given its estimators (``kf`` today).
So a new estimator gets its column without a change here or in the node. An estimator that reports a status (an
attribute ``status``, an integer code, e.g. the adaptive estimator's ``AdaptiveStatus``) also gets a column
``<name>_status`` after the log-only estimates.

A sink takes the rows (:class:`SignalSink`): the node calls ``start(columns)`` once, when it is built, and
``append(row)`` once per cycle, with the values in column order. The bench's sinks are in
``hil.core.signal_log`` (a streaming ``signals.csv``, an in-memory column store).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class Column:
    """One column of ``signals.csv``: its name (with the unit in it), the unit, what it holds."""

    name: str
    unit: str
    meaning: str


PREDICTOR = "pred"  # the pure predictor: runs on the TCU's own duty alone (not a slip-based estimator)
ROBUST = "est"  # the paper's robust (Walcott-Zak) observer
LUENBERGER = "luen"  # the same design with eta = 0
KALMAN = "kf"  # the disturbance-state Kalman filter (the actuator monitor watches its disturbance)
ADAPTIVE = "adaptive"  # the clutch-gain-adaptive estimator (tcu_emulator.adaptive_estimator)
# TCU_Observer signal -> the estimator whose estimate it carries, in the frame's (and the columns') order
OBSERVER_FRAME_ESTIMATES = (("PressureEst", ROBUST), ("PressurePred", PREDICTOR), ("PressureLuen", LUENBERGER))
PUBLISHED = tuple(name for _, name in OBSERVER_FRAME_ESTIMATES)
NOT_ESTIMATOR_NAMES = ("true", "demand")  # pressure_true_bar (bench truth), pressure_demand_bar (controller)


def estimate_column(name: str) -> str:
    """The column of estimator ``name``: ``pressure_<name>_bar``."""
    return f"pressure_{name}_bar"


HEAD = (
    Column("t_s", "s", "node time of the cycle"),
    Column("slip_rpm", "rpm", "clutch slip from PT_Speeds (engine minus turbine speed)"),
    Column("target_slip_rpm", "rpm", "the target slip in force: the scenario's, or BENCH_Control's override"),
    Column("duty_pct", "%", "solenoid duty commanded (TccDuty)"),
    Column("pressure_true_bar", "bar", "bench truth from BENCH_PressureTrue (logged, never used); empty if none"),
)
MIDDLE = (
    Column("pressure_demand_bar", "bar", "the slip controller's pressure demand; empty outside slip control"),
    Column("engine_speed_rpm", "rpm", "from PT_Speeds"),
    Column("turbine_speed_rpm", "rpm", "from PT_Speeds"),
    Column("engine_torque_est_nm", "N m", "the engine ECU's torque estimate from PT_EngineTorque"),
    Column("vehicle_speed_kph", "km/h", "from PT_EngineTorque"),
    Column("gear", "-", "engaged gear from PT_EngineTorque (0: none yet)"),
    Column("mode", "-", "TccMode sent (tcc_can.enums.TccMode)"),
    Column("inputs_valid", "0/1", "speeds and torque E2E-VALID, fresh, gear known"),
    Column("late", "0/1", "the cycle started more than a period after its due time"),
)
TAIL = (
    Column("e2e_speeds_state", "-", "E2E state of PT_Speeds: 0 NODATA, 1 INIT, 2 VALID, 3 INVALID"),
    Column("e2e_torque_state", "-", "E2E state of PT_EngineTorque: 0 NODATA, 1 INIT, 2 VALID, 3 INVALID"),
    Column("diag_ratio", "-", "actuator monitor: |w| over its bound; empty without a monitor"),
    Column("diag_state", "-", "actuator monitor: 0 PASSED, 1 PENDING, 2 CONFIRMED; -1 without a monitor"),
    Column("solenoid_current_A", "A", "coil current read-back from PT_EngineTorque (SolenoidCurrent)"),
    Column("command_loss", "0/1", "the read-back far below what the commands lead to: command not applied"),
    Column("oil_temp_degC", "degC", "oil temperature the actuator model is scheduled by: TransOilTemp from "
           "PT_TransStatus, or the model's reference temperature without a fresh plausible frame"),
    Column("oil_temp_from_can", "0/1", "oil_temp_degC is from CAN (a plausible PT_TransStatus at most "
           "tcu.oil_temp_timeout_cycles old); 0: the reference temperature"),
    Column("control_overrides", "-", "BENCH_Control's override mask in force: 1 target slip, 2 throttle, 4 grade, "
           "8 gear (the plant takes the last three); 0: the scenario's profiles"),
)


def published_columns() -> tuple[Column, ...]:
    return tuple(Column(estimate_column(name), "bar", f"{signal} on TCU_Observer")
                 for signal, name in OBSERVER_FRAME_ESTIMATES)


def log_only_estimators(estimator_names) -> tuple[str, ...]:
    """The estimators whose estimate only the log holds (not carried on TCU_Observer), in the given order."""
    return tuple(name for name in estimator_names if name not in PUBLISHED)


def status_column(name: str) -> str:
    """The status column of estimator ``name`` (an estimator with a ``status``): ``<name>_status``."""
    return f"{name}_status"


def signal_columns(estimator_names=(), status_names=()) -> tuple[Column, ...]:
    """The columns of a TCU with estimators named ``estimator_names`` (``ValueError`` for a bad name), of which
    those named in ``status_names`` report a status (an integer code, after the log-only estimates)."""
    names = tuple(estimator_names)
    for name in names:
        if not name.isidentifier() or name != name.lower():
            raise ValueError(f"estimator name {name!r}: expected a lower-case identifier (it names a column)")
        if name == PREDICTOR or name in NOT_ESTIMATOR_NAMES:
            raise ValueError(f"estimator name {name!r} is taken (pressure_{name}_bar is another column)")
    if len(set(names)) != len(names):
        raise ValueError(f"estimator names must differ, got {', '.join(names)}")
    extra = tuple(Column(estimate_column(name), "bar", f"estimator {name}") for name in log_only_estimators(names))
    statuses = tuple(Column(status_column(name), "-", f"estimator {name}: its status code") for name in names
                     if name in tuple(status_names))
    return HEAD + published_columns() + MIDDLE + extra + statuses + TAIL


def column_names(estimator_names=(), status_names=()) -> tuple[str, ...]:
    return tuple(c.name for c in signal_columns(estimator_names, status_names))


class SignalSink(Protocol):
    """Where the TCU's rows go: ``start(columns)`` once, then ``append(row)`` per cycle (values in order)."""

    def start(self, columns: tuple[str, ...]) -> None: ...

    def append(self, row: tuple) -> None: ...
