# The Hammerstein model identified over the closed loop's operating band, on the rig's transducer:
# hil identify --out DIR --center 67 --amplitude 10 --static-from-staircase --no-pwm-ripple
# (a 57-77 % multisine for the dynamics, phi from a 40-90 % staircase; BENCH_PressureSensor, plant without
# PWM ripple). Use: hil study paper --config configs/band-model.yaml --out DIR (README "Identifying the actuator")
actuator_model_file: configs/actuator_model_band.yaml
