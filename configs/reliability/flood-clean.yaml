# Reliability figure (README "Reliability"): configs/reliability/flood.yaml without its flood, the clean run
# beside it: hil run --bus remote --scenario configs/reliability/flood-clean.yaml
name: flood-clean
description: the flood scenario without its flood (the clean run beside it)
duration_s: 10
gear: 3
initial_speed_kph: 60
initial_slip_rpm: 80
grade_pct: 2.5
throttle_pct: 35
target_slip_rpm: 80
checks:
  - {metric: status, equals: ok}
  - {metric: e2e.failsafe_entries, max: 0}
