format: tcc-hil actuator model
version: 1
conventions:
  polynomials: coefficients of q^0, q^-1, ... (a[0] = 1; b[0] is the direct feedthrough, 0 for Eq. 2)
  input: v = phi(duty_pct) * (duty_pct - u_offset_pct); phi = 1 for arx and reduced; P in bar
  hammerstein_poly: phi coefficients in powers of duty_pct, highest first (numpy.polyval); duty clipped to duty_range_pct
    before evaluating phi
  continuous: 'Tustin: G(s) = (num[0] s + num[1]) / (den[0] s^2 + den[1] s + den[2]) + feedthrough'
  hammerstein_play: 'play_halfwidth_pct h: the duty first passes a play operator, u_p(k) = min(max(u_p(k-1), u(k)
    - h), u(k) + h), u_p(0) = u(0); 0 or absent: none'
sample_time_s: 0.01
arx:
  na: 10
  nb: 10
  u_offset_pct: 60.0
  a: [1.0, -1.4948345946533554, 0.40491243018678225, 0.21833238466720112, -0.0008682576415808206, -0.08311544280757675,
    0.08212473247079839, -0.0452938724509656, -0.04294599597488646, 0.07021937223221847, -0.05704563667772709]
  b: [0.0, 1.9714181386193195, -23.21638977243409, 113.89342626290858, -316.6811628788386, 560.3509943474675, -661.3283536660896,
    524.3014686787221, -270.73110416358145, 83.02925574843051, -11.584754584193547]
reduced:
  a: [1.0, -1.6116651505459973, 0.7004905978108917]
  b: [0.0, -0.0005793169849319657, 0.009733517092803678]
  natural_frequency_hz: 5.19419168902976
  damping: 0.5453695058412878
  hankel_singular_values: [787.1413808498443, 495.81192164269027, 215.93026768171205, 54.610521531233935, 19.93483749460162,
    1.4896110838433345, 0.7039369788345953, 0.013050933573095926, 0.006160949595663086, 0.004423813536610531]
  band_singular_values: [0.07924778942621989, 0.02449936570563103, 0.005762658709861078, 0.0043320224776958495,
    0.003866830904603021, 0.0018256557910218201, 0.0005844194359650256, 0.0003743226716888474, 1.0942781126789759e-05,
    2.0245614763511688e-08]
  band_hz: 10.0
  method: balanced truncation with band-limited Gramians (0-10 Hz)
  in_band_max_rel_error: 0.08643257772147035
  check_hz: 6.0
  continuous:
    num: [-1.2881132359299041, 107.21271617230535]
    den: [1.0, 36.17093215953874, 1072.720657039867]
    feedthrough: 0.0031136319851056775
hammerstein:
  degree: 3
  poly: [-2.2406074930754217e-05, 0.004308077595478736, -0.25130217287700807, 5.240111970249404]
  duty_range_pct: [40.0, 90.0]
  play_halfwidth_pct: 0.0
  normalisation: mean of phi over the fitting data = 1
  method: 'phi: LS fit of the steady-state staircase; linear part: Steiglitz-McBride prefiltered LS on the multisine,
    unit static gain'
  phi_source: staircase
  a: [1.0, -1.5526770033074233, 0.6509680522826956]
  b: [0.0, -0.002347666288938782, 0.011392004387214669]
  natural_frequency_hz: 5.561958465630721
  damping: 0.6142114869204844
  continuous:
    num: [-1.6092818103470674, 107.66225406622111]
    den: [1.0, 43.57935310071506, 1227.240187595212]
    feedthrough: 0.004288761844006021
  degree_selection:
    criterion: validation simulation MSE
    scores:
      0:
        pred_mse: 0.0007243068658127146
        sim_mse: 0.016665351662486203
        static_cv_rms: 0.3869376022531441
      1:
        pred_mse: 0.000666210839847751
        sim_mse: 0.010311322130402506
        static_cv_rms: 0.14530893822440089
      2:
        pred_mse: 0.0007071244560152615
        sim_mse: 0.015215096104665893
        static_cv_rms: 0.13154330082218987
      3:
        pred_mse: 0.000660891320669403
        sim_mse: 0.010290847991887557
        static_cv_rms: 0.10076134336037222
      4:
        pred_mse: 0.0006569322093901436
        sim_mse: 0.0098883382134336
        static_cv_rms: 0.10412799948929218
  static_experiment:
    duty_pct: [40.0, 42.5, 45.0, 47.5, 50.0, 52.5, 55.0, 57.5, 60.0, 62.5, 65.0, 67.5, 70.0, 72.5, 75.0, 77.5, 80.0,
      82.5, 85.0, 87.5, 90.0, 90.0, 87.5, 85.0, 82.5, 80.0, 77.5, 75.0, 72.5, 70.0, 67.5, 65.0, 62.5, 60.0, 57.5,
      55.0, 52.5, 50.0, 47.5, 45.0, 42.5, 40.0]
    pressure_bar: [-1.275, -1.1305, -0.988, -0.8375, -0.6805, -0.532, -0.362, -0.1875, -0.0135, 0.0, 0.331, 0.553,
      0.872, 1.2655, 1.652, 1.9235, 2.192, 2.4935, 2.768, 3.0335, 3.2845, 3.29, 3.154, 2.8965, 2.62, 2.3305, 2.056,
      1.782, 1.3835, 1.022, 0.714, 0.443, 0.2115, 0.0105, -0.002, -0.2745, -0.3875, -0.502, -0.64, -0.772, -0.906,
      -1.0455]
    rms_residual_bar: 0.08981606154660775
metrics:
  fit:
    mse_arx10: 0.0006990849275169274
    mse_reduced: 0.0007881178191149965
    mse_hammerstein: 0.0006890756030817592
    sim_mse_arx10: 0.014115800239750304
    sim_mse_reduced: 0.020635297466750305
    sim_mse_hammerstein: 0.010842913687207243
    n_samples: 1024
  validation:
    mse_arx10: 0.0006828434078253137
    mse_reduced: 0.0007635809925073772
    mse_hammerstein: 0.000660891320669403
    sim_mse_arx10: 0.013578876608280624
    sim_mse_reduced: 0.021459296095317763
    sim_mse_hammerstein: 0.010290847991887557
    n_samples: 1024
notes: []
excitation:
  seed: 1
  n_samples: 1024
  n_sines: 50
  band_hz: [0.0, 10.0]
  offset_pct: 67.0
  amplitude_pct: 10.0
  phases: random
  line_amplitudes: pink
  model_u_offset_pct: 60.0
  staircase:
    levels_pct: [40.0, 42.5, 45.0, 47.5, 50.0, 52.5, 55.0, 57.5, 60.0, 62.5, 65.0, 67.5, 70.0, 72.5, 75.0, 77.5,
      80.0, 82.5, 85.0, 87.5, 90.0, 90.0, 87.5, 85.0, 82.5, 80.0, 77.5, 75.0, 72.5, 70.0, 67.5, 65.0, 62.5, 60.0,
      57.5, 55.0, 52.5, 50.0, 47.5, 45.0, 42.5, 40.0]
    hold_s: 0.5
    ramp_s: 0.2
    average_s: 0.2
    order: up then down, first level approached from below
source:
  scenario: identification
  bus: lockstep virtual
measurement:
  pressure: BENCH_PressureSensor
  pwm_ripple: false
  sensor:
    publish: true
    noise_sigma_bar: 0.01
    quantisation_step_bar: 0.01
    lag_time_constant_s: 0.002
    seed: 1
metrics_against_truth:
  fit:
    mse_arx10: 0.000373999652021064
    mse_reduced: 0.0003982763550063398
    mse_hammerstein: 0.0003235639167400966
    sim_mse_arx10: 0.014095919205006892
    sim_mse_reduced: 0.020680850618652328
    sim_mse_hammerstein: 0.010919001394402703
    n_samples: 1024
  validation:
    mse_arx10: 0.0003189475083234145
    mse_reduced: 0.0003444346004855836
    mse_hammerstein: 0.00026722780368504287
    sim_mse_arx10: 0.01349846979133994
    sim_mse_reduced: 0.02143235182468134
    sim_mse_hammerstein: 0.010255254445103256
    n_samples: 1024
steady_state:
  map_duty_pct: [40.0, 41.0, 42.0, 43.0, 44.0, 45.0, 46.0, 47.0, 48.0, 49.0, 50.0, 51.0, 52.0, 53.0, 54.0, 55.0,
    56.0, 57.0, 58.0, 59.0, 60.0, 61.0, 62.0, 63.0, 64.0, 65.0, 66.0, 67.0, 68.0, 69.0, 70.0, 71.0, 72.0, 73.0,
    74.0, 75.0, 76.0, 77.0, 78.0, 79.0, 80.0, 81.0, 82.0, 83.0, 84.0, 85.0, 86.0, 87.0, 88.0, 89.0, 90.0, 91.0,
    92.0, 93.0, 94.0, 95.0, 96.0, 97.0, 98.0, 99.0, 100.0]
  map_pressure_bar: [-1.2804, -1.2244, -1.1731, -1.1158, -1.0559, -1.0011, -0.9453, -0.8886, -0.8256, -0.7668, -0.7004,
    -0.6401, -0.5789, -0.51, -0.4473, -0.3778, -0.3131, -0.2473, -0.1741, -0.105, -0.0333, -0.0001, 0.0, 0.0125,
    0.1215, 0.2282, 0.343, 0.4618, 0.5719, 0.7, 0.8347, 0.9758, 1.1222, 1.2916, 1.449, 1.6056, 1.748, 1.8571, 1.9671,
    2.0773, 2.1869, 2.3042, 2.4193, 2.5314, 2.6482, 2.7591, 2.8712, 2.9745, 3.0761, 3.1717, 3.275, 3.7448, 3.7451,
    3.7451, 3.7451, 3.7451, 3.7451, 3.7451, 3.7451, 3.7451, 3.7451]
  mse:
    arx10: 0.12044021045010636
    reduced: 0.09433219189395597
    hammerstein: 0.0300414869660514
  error_at_75_90_pct:
    '75':
      arx10: -0.2077
      reduced: -0.0598
      hammerstein: 0.0131
    '90':
      arx10: -0.4792
      reduced: -0.1833
      hammerstein: -0.0058
