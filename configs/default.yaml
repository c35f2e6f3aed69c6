# Bench configuration. Units are in the key names; every key is checked (unknown keys are errors).
# Sources: DESIGN.md §2 (public data where stated, otherwise engineering guesses marked "guess").
bus:
  interface: virtual          # overridden by --bus / -i; 'hil run' without --lockstep needs remote or socketcan
  channel: tcc-hil
  bitrate: 500000
  remote_url: ""               # empty: 'hil run --bus remote' serves on a free loopback port (printed)
  remote_token: ""             # optional: the bench's bus server admits only clients that know it

plant:
  engine_inertia_kgm2: 0.2    # engine + flywheel + impeller + oil, 0.15-0.25 (guess)
  step_s: 0.001               # 1 kHz fixed step
  clutch:
    friction_coefficient: 0.12   # 0.10-0.15 (guess); k_c = 27.5 N m/bar with the radii below
    outer_radius_m: 0.125
    inner_radius_m: 0.095
    damping_nms_per_rad: 1.0     # 0.5-2 (guess)
  vehicle:
    mass_kg: 1400.0              # 1300-1450 (guess)
    passengers_kg: 0.0

plant_node:
  period_s: 0.01
  command_timeout_s: 0.1
  # The rig's pressure transducer (plant_sim/pressure_sensor.py): BENCH_PressureSensor, bench-only, every
  # period; 'hil identify' fits on it by default (--sensor none: on the truth, BENCH_PressureTrue). Guesses:
  # a 0-10 bar transducer of the +-0.5 % FS class read by a 10-bit converter (9.8 mbar), with snubber/hose.
  pressure_sensor:
    publish: true
    noise_sigma_bar: 0.01          # white Gaussian noise, RMS
    quantisation_step_bar: 0.01    # converter step (mid-tread); 0: none (the frame's 1 mbar remains)
    lag_time_constant_s: 0.002     # first-order lag at the plant step; 0: none
    seed: 1

tcu:
  cycle_s: 0.01
  # What a car can have: E2E-valid PT_Speeds / PT_EngineTorque frames outside these are rejected
  # (frames.rejected_by_reason.plausibility, an E2E error: the TCU goes to its fail-safe). Besides these:
  # DBC ranges, gear 1..number of gears, throttle 0-100 %, SlipSpeed = EngineSpeed - TurbineSpeed within
  # 0.6 rpm (the signals' resolutions). Measured on the plant: at most 53 rpm per cycle (5,300 rpm/s), torque
  # at most on the curve below (+ its ECU error), at least -18.5 N m (tcu_emulator/plausibility.py).
  plausibility:
    engine_speed_max_rpm: 8000.0          # the engine's redline is 6500 rpm
    turbine_speed_max_rpm: 8000.0
    vehicle_speed_max_kph: 260.0
    engine_speed_rate_max_rpm_per_s: 20000.0   # free revving: ~183 N m / 0.2 kg m^2 = 8,700 rpm/s
    # full-load curve of the 2.0 L engine (supplier data), with the idle governor's 60 N m reserve below idle
    engine_full_load_speed_rpm: [0, 600, 1000, 1500, 2000, 2500, 3000, 3500, 4000, 4500, 5000, 5500, 6000, 6500]
    engine_full_load_torque_nm: [60, 155, 130, 150, 160, 168, 175, 180, 183, 180, 174, 165, 150, 120]
    engine_drag_torque_nm: 25.0           # friction at the redline (coast), as a positive number
    engine_torque_margin_nm: 30.0         # beyond the curve and the drag: the estimate's error (10 N m) and lag
    oil_temp_min_degC: -40.0              # PT_TransStatus.TransOilTemp: automatic transmission fluid's range
    oil_temp_max_degC: 150.0

controller:
  kp_bar_per_rpm: 0.004
  ki_bar_per_rpm_s: 0.02
  feedforward: true

# The TCU's calibration: nominal values it is built with (not the plant's truth).
calibration:
  engine_inertia_kgm2: 0.2
  vehicle_inertia_by_gear_kgm2: [1.04, 3.45, 8.01, 15.74]   # (m r_w^2 + I_wheels)/(r_t r_f)^2 + I_turbine, 1400 kg
  clutch_gain_nm_per_bar: 27.5
  damping_nms_per_rad: 1.0
  converter_speed_ratio: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.81, 0.82, 0.83, 0.84, 0.85, 0.86, 0.87, 0.88, 0.89, 0.9, 0.92, 0.94]
  converter_k_rpm_per_sqrt_nm: [186.0, 185.46, 183.82, 183.55, 186.14, 189.92, 196.55, 206.84, 220.52, 222.27, 224.85, 227.28, 230.12, 233.78, 237.29, 242.99, 248.4, 256.93, 267.48, 292.12, 330.84]
  converter_torque_ratio: [2.232, 2.075, 1.975, 1.846, 1.72, 1.564, 1.409, 1.254, 1.096, 1.08, 1.061, 1.043, 1.028, 1.012, 1.002, 1.002, 1.001, 0.998, 0.999, 1.001, 1.002]
  road_load_a0_n: 178.5          # m g f_r = 1400 * 9.81 * 0.013
  road_load_a2_n_per_mps2: 0.403 # 0.5 rho C_d A = 0.5 * 1.2 * 0.32 * 2.1
  tire_radius_m: 0.30
  overall_ratio_by_gear: [11.487, 6.180, 4.042, 2.878]

# written by 'hil identify --oil-temps-degC 20,80,120': the model scheduled by the oil temperature on CAN
# (PT_TransStatus; top level the 80 degC model, numerically configs/actuator_model.yaml, which runs beside it as
# the fixed reference predictor 'ref'). The unscheduled model: --config configs/unscheduled-model.yaml.
actuator_model_file: configs/actuator_model_scheduled.yaml

diagnosis:
  enabled: true
  confirm_s: 0.5       # the actuator monitor confirms a fault after 0.5 s beyond the uncertainty bound

# Named plant variations (scenarios list them under 'variations:'). Each holds plant overrides only.
variations:
  nominal: {plant: {}}
  light: {plant: {vehicle: {mass_kg: 1300.0}}}
  full_load: {plant: {vehicle: {passengers_kg: 400.0}}}          # 5 occupants + luggage (guess)
  mu_low: {plant: {clutch: {friction_coefficient: 0.10}}}
  mu_high: {plant: {clutch: {friction_coefficient: 0.15}}}
  damping_low: {plant: {clutch: {damping_nms_per_rad: 0.5}}}
  damping_high: {plant: {clutch: {damping_nms_per_rad: 2.0}}}
  hot_oil: {plant: {actuator: {oil_temp_degC: 120.0}}}           # thinner oil: faster, lower gain at high duty
  cold_oil: {plant: {actuator: {oil_temp_degC: 20.0}}}
  pwm_ripple: {plant: {actuator: {pwm_ripple: true}}}             # coil sees the on/off 50 Hz PWM
  # Actuator unit-to-unit spread: two production units other than the nominal one 'hil identify' saw. Every
  # value is a guess inside a stated tolerance (README "Plant model variations"): spring load (catalogue
  # class +-10 %, a valve spring select-fitted to +-2 %), solenoid exhaust orifice (+-2 % area: +-0.015 mm on
  # 1.4 mm), coil resistance (+-1.5 %), control-valve friction (+40 / -30 %: finish, clearance), feed-edge
  # overlap (+-0.01 mm), dashpot orifice (+-10-15 %), apply-side leak (x0.8 / x1.25: clearance^3) and the
  # converter's compliance (+-15 %). Measured with hil plant-check --variation NAME.
  actuator_unit_b:   # reads high: zero pressure at a lower duty, more gain, faster, more friction
    plant: {actuator: {cv_spring_preload_N: 8.6044, sol_exhaust_area_mm2: 1.57, coil_resistance_ohm: 11.88,
                       cv_coulomb_friction_N: 0.868, cv_overlap_mm: 0.07, cv_dashpot_N_s_per_m: 324.0,
                       engage_drain_lpm_per_bar: 0.28, chamber_bulk_modulus_bar: 1150.0}}
  actuator_unit_c:   # reads low: zero pressure at a higher duty, less gain, wider dead band, less friction
    plant: {actuator: {cv_spring_preload_N: 8.9556, sol_exhaust_area_mm2: 1.63, coil_resistance_ohm: 12.18,
                       cv_coulomb_friction_N: 0.434, cv_overlap_mm: 0.09, cv_dashpot_N_s_per_m: 414.0,
                       engage_drain_lpm_per_bar: 0.4375, chamber_bulk_modulus_bar: 850.0}}
  torque_error: {plant: {engine: {estimate_random_nm: 10.0}}}     # ECU estimate +-10 N m uniform
  # actuator faults (hil study diagnosis): what the on-board monitor should find
  actuator_leak: {plant: {actuator: {engage_drain_lpm_per_bar: 1.4}}}         # apply-side leak x4 (worn seal)
  actuator_leak_severe: {plant: {actuator: {engage_drain_lpm_per_bar: 3.5}}}  # x10
  actuator_sticky: {plant: {actuator: {cv_coulomb_friction_N: 1.9}}}          # control-valve friction x3 (dirt)
  actuator_low_modulator: {plant: {actuator: {modulator_setpoint_bar: 3.6}}}  # reducing valve 0.55 bar low
  actuator_weak_supply: {plant: {actuator: {supply_voltage_V: 10.5}}}         # 12 V -> 10.5 V at the solenoid
