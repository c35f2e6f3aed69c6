# Actuator identification drive: the TCU plays the excitation duty, the plant just runs.
name: identification
description: 3rd gear at 50 km/h, 20 % throttle; the duty comes from the multisine schedule
duration_s: 45
gear: 3
initial_speed_kph: 50
initial_slip_rpm: 150
throttle_pct: 20
target_slip_rpm: 0
