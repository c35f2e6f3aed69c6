# Reliability figure (README "Reliability"): the TCU's process killed (SIGKILL) at 5.5 s of an 80 rpm slip
# control; real time only: hil run --bus remote --scenario configs/reliability/kill-tcu.yaml
name: kill-tcu
description: SIGKILL of the TCU at 5.5 s; the run must fail and name it
duration_s: 8
gear: 3
initial_speed_kph: 60
initial_slip_rpm: 80
grade_pct: 2.5
throttle_pct: 35
target_slip_rpm: 80
faults:
  - {node: tcu, kind: kill, at_s: 5.5}
checks:
  - {metric: status, equals: failed}
  - {metric: failure.node, equals: tcu}
