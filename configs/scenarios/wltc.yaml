# WLTC class 3b drive cycle (configs/cycles/wltc_class3b.csv): a driver (PI on speed -> throttle and brake)
# follows the trace; the TCU shifts the 4-speed gearbox by its shift schedule and runs TCC slip control only
# in its lock-up gears (3rd, 4th) above 40 km/h with the throttle open, the clutch open through every shift.
# The whole cycle is 1800 s (--duration 1800); the file's 300 s (the low phase's first three trips, up to
# 56.5 km/h, 1st-4th gear) keeps CI fast.
name: wltc
description: WLTC class 3b drive cycle, driver PI on speed, TCU shift and lock-up schedules, 60 rpm slip target
duration_s: 300
drive_cycle: wltc_class3b
tcu_shifts: true
gear: 1
initial_speed_kph: 0
initial_slip_rpm: 750
grade_pct: 0
target_slip_rpm: 60
# acceptance: the driver holds the trace within the WLTP's +-2 km/h speed band in RMS; every gear used, the TCU
# shifts and the gearbox follows; the estimators scored in slip control (the model is identified there; with
# the clutch open its duty-0 pressure is off by ~2 bar, see README) within 0.3 bar RMS, transients included
checks:
  - {metric: drive_cycle.speed_rms_kph, max: 2.0}
  - {metric: drive_cycle.gears_used, equals: 4}
  - {metric: drive_cycle.gear_changes, min: 10}
  - {metric: drive_cycle.slip_control_share, min: 0.02}
  - {metric: e2e.failsafe_entries, equals: 0}
  - {metric: timing.deadline_misses, equals: 0}
  - {metric: drive_cycle.slip_control.est.rms, max: 0.3}
  - {metric: drive_cycle.slip_control.luen.rms, max: 0.3}
  - {metric: drive_cycle.slip_control.kf.rms, max: 0.3}
  - {metric: drive_cycle.slip_control.pred.rms, max: 0.3}
