# Default bench scenario: 4th gear at 60 km/h, part throttle, TCC slip control with target steps.
name: slip-steps
description: 4th gear, 60 km/h, 25 % throttle; target slip 80 -> 40 -> 120 -> 60 rpm
duration_s: 30
gear: 4
initial_speed_kph: 60
initial_slip_rpm: 80
throttle_pct: 25
grade_pct: 0
target_slip_rpm: [[0, 80], [8, 80], [8.01, 40], [16, 40], [16.01, 120], [23, 120], [23.01, 60]]
