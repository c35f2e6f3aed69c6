# The paper's HIL (Sec. 5, combined case) as it ran: mu at its extreme (0.15), damping 2.0 and the bounded random
# torque error, on an actuator unit other than the one the TCU's model was identified on (actuator_unit_b)
name: paper-hils
description: "Paper Sec. 5 combined case on another actuator unit: mu 0.15, c 2.0, random torque error +-10 N m, actuator_unit_b"
duration_s: 20
gear: 3
initial_speed_kph: 60
initial_slip_rpm: 60
grade_pct: 2.5
throttle_pct: [[0.0, 35.0], [0.5, 36.55], [1.0, 37.94], [1.5, 39.05], [2.0, 39.76], [2.5, 40.0], [3.0, 39.76], [3.5, 39.05], [4.0, 37.94], [4.5, 36.55], [5.0, 35.0], [5.5, 33.45], [6.0, 32.06], [6.5, 30.95], [7.0, 30.24], [7.5, 30.0], [8.0, 30.24], [8.5, 30.95], [9.0, 32.06], [9.5, 33.45], [10.0, 35.0], [10.5, 36.55], [11.0, 37.94], [11.5, 39.05], [12.0, 39.76], [12.5, 40.0], [13.0, 39.76], [13.5, 39.05], [14.0, 37.94], [14.5, 36.55], [15.0, 35.0], [15.5, 33.45], [16.0, 32.06], [16.5, 30.95], [17.0, 30.24], [17.5, 30.0], [18.0, 30.24], [18.5, 30.95], [19.0, 32.06], [19.5, 33.45], [20.0, 35.0]]
target_slip_rpm: [[0, 60], [4, 60], [4.01, 40], [8, 40], [8.01, 80], [12, 80], [12.01, 50], [16, 50], [16.01, 70]]
variations: ['mu_high', 'damping_high', 'actuator_unit_b']
plant:
  engine:
    estimate_random_nm: 10.0
    estimate_seed: 7
