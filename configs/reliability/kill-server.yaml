# Reliability figure (README "Reliability"): the bus server's process (the bench's own, --bus remote) killed
# (SIGKILL) at 5.5 s of an 80 rpm slip control; real time only:
# hil run --bus remote --scenario configs/reliability/kill-server.yaml
name: kill-server
description: SIGKILL of the server at 5.5 s; the run must fail and name it
duration_s: 8
gear: 3
initial_speed_kph: 60
initial_slip_rpm: 80
grade_pct: 2.5
throttle_pct: 35
target_slip_rpm: 80
faults:
  - {node: server, kind: kill, at_s: 5.5}
checks:
  - {metric: status, equals: failed}
  - {metric: failure.node, equals: server}
