# Nominal mechanics; another production unit of the actuator than the one identified (actuator_unit_c: reads
# low, wider dead band, less friction)
name: actuator-unit-spread
description: "Nominal car, another actuator unit than the identified one (actuator_unit_c)"
duration_s: 20
gear: 3
initial_speed_kph: 60
initial_slip_rpm: 60
grade_pct: 2.5
throttle_pct: [[0.0, 35.0], [0.5, 36.55], [1.0, 37.94], [1.5, 39.05], [2.0, 39.76], [2.5, 40.0], [3.0, 39.76], [3.5, 39.05], [4.0, 37.94], [4.5, 36.55], [5.0, 35.0], [5.5, 33.45], [6.0, 32.06], [6.5, 30.95], [7.0, 30.24], [7.5, 30.0], [8.0, 30.24], [8.5, 30.95], [9.0, 32.06], [9.5, 33.45], [10.0, 35.0], [10.5, 36.55], [11.0, 37.94], [11.5, 39.05], [12.0, 39.76], [12.5, 40.0], [13.0, 39.76], [13.5, 39.05], [14.0, 37.94], [14.5, 36.55], [15.0, 35.0], [15.5, 33.45], [16.0, 32.06], [16.5, 30.95], [17.0, 30.24], [17.5, 30.0], [18.0, 30.24], [18.5, 30.95], [19.0, 32.06], [19.5, 33.45], [20.0, 35.0]]
target_slip_rpm: [[0, 60], [4, 60], [4.01, 40], [8, 40], [8.01, 80], [12, 80], [12.01, 50], [16, 50], [16.01, 70]]
variations: ['actuator_unit_c']
