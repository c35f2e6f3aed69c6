"""Message names of the CAN matrix (``dbc/tcc_hil.dbc``), defined once for both nodes and the bench.

The DBC is the truth for IDs, layout and scaling; these names are how code refers to its messages.
A test checks that every name here is a message of the DBC and every DBC message has a name here.
"""
from __future__ import annotations

SPEEDS = "PT_Speeds"  # plant -> TCU: slip, engine and turbine speed
ENGINE_TORQUE = "PT_EngineTorque"  # plant -> TCU: the engine ECU's torque estimate, throttle, gear, speed;
# the solenoid current read-back (SolenoidCurrent: what the driver stage measures, as a real TCU has it)
TRANS_STATUS = "PT_TransStatus"  # plant -> TCU: the transmission oil (sump) temperature, 100 ms, as an ECU sends it
TCC_COMMAND = "TCU_TccCommand"  # TCU -> plant: duty, mode, target slip
OBSERVER = "TCU_Observer"  # TCU -> bench: the estimates
PRESSURE_TRUE = "BENCH_PressureTrue"  # plant -> bench: the true pressure (for scoring; never for control)
PRESSURE_SENSOR = "BENCH_PressureSensor"  # plant -> bench: the pressure as the rig's transducer gives it
BENCH_CONTROL = "BENCH_Control"  # bench/script/panel -> plant and TCU: live overrides (tcc_can.bench_control)

ALL = (SPEEDS, ENGINE_TORQUE, TRANS_STATUS, TCC_COMMAND, OBSERVER, PRESSURE_TRUE, PRESSURE_SENSOR, BENCH_CONTROL)
PLANT_SENDS = (SPEEDS, ENGINE_TORQUE, TRANS_STATUS, PRESSURE_TRUE, PRESSURE_SENSOR)
TCU_SENDS = (TCC_COMMAND, OBSERVER)
BENCH_SENDS = (BENCH_CONTROL,)
