# Reliability figure (README "Reliability"): a foreign sender floods the bus at 100 % load (all the bus time the
# bench's own frames leave, 500 kbit/s: 31 frames of 8 bytes per 10 ms beside the bench's 6) from 3 to 6 s of
# an 80 rpm slip control; the bench's IDs win arbitration. Real time: hil run --bus remote --scenario
# configs/reliability/flood.yaml; beside it configs/reliability/flood-clean.yaml (the same without the flood).
name: flood
description: 100 % bus load from foreign IDs 3-6 s; the bench's frames keep their slots
duration_s: 10
gear: 3
initial_speed_kph: 60
initial_slip_rpm: 80
grade_pct: 2.5
throttle_pct: 35
target_slip_rpm: 80
faults:
  - {kind: flood, from_s: 3.0, to_s: 6.0, rate_hz: 100000, ids: [0x700, 0x7FF], dlc: 8}
checks:
  - {metric: status, equals: ok}
  - {metric: e2e.failsafe_entries, max: 0}
