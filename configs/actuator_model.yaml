format: tcc-hil actuator model
version: 1
conventions:
  polynomials: coefficients of q^0, q^-1, ... (a[0] = 1; b[0] is the direct feedthrough, 0 for Eq. 2)
  input: v = phi(duty_pct) * (duty_pct - u_offset_pct); phi = 1 for arx and reduced; P in bar
  hammerstein_poly: phi coefficients in powers of duty_pct, highest first (numpy.polyval); duty clipped to duty_range_pct
    before evaluating phi
  continuous: 'Tustin: G(s) = (num[0] s + num[1]) / (den[0] s^2 + den[1] s + den[2]) + feedthrough'
sample_time_s: 0.01
arx:
  na: 10
  nb: 10
  u_offset_pct: 60.0
  a: [1.0, -2.570697319924648, 2.658068083102465, -1.3807328525918952, 0.17766666136254528, 0.2993227948967492,
    0.08907528251790824, -0.8605236746636016, 1.0442344186496544, -0.551932909149732, 0.09559575379194245]
  b: [0.0, 0.7747928553318735, -6.694668739785521, 26.656052131640884, -63.92472753075653, 101.70465637621452, -111.33971651555703,
    83.93827395128052, -42.09927219957263, 12.786656553265901, -1.8021971312433336]
reduced:
  a: [1.0, -1.8685460894484183, 0.8685771242257287]
  b: [0.0, 0.011358397758068683, -0.011418288019206635]
  natural_frequency_hz: 0.09180437149465515
  damping: 12.213337636407937
  hankel_singular_values: [54.537390525992315, 35.9775996663141, 11.72197964540578, 8.692288405866833, 1.0284790977847937,
    0.7930664760520473, 0.09675768665500291, 0.05103292400927059, 0.008900283261791573, 0.006138771928870779]
  band_singular_values: [1.0272044509599736, 0.059375930313342234, 0.01811207336663621, 0.0029643528087343624, 0.001289647768676378,
    0.00019679095068495745, 0.00012672933724090847, 5.9462929913776855e-05, 3.122291769449255e-05, 5.9317523358433035e-08]
  band_hz: 10.0
  method: balanced truncation with band-limited Gramians (0-10 Hz)
  in_band_max_rel_error: 0.02498824307133432
  check_hz: 6.0
  continuous:
    num: [1.3078800736082756, -0.6390060988340454]
    den: [1.0, 14.066742599590457, 0.3321782615774908]
    feedthrough: -0.006094710951443973
hammerstein:
  degree: 1
  poly: [-0.009860130143562525, 1.5916078086137513]
  duty_range_pct: [45.0, 74.88376521782746]
  normalisation: mean of phi over the fitting data = 1
  method: Steiglitz-McBride prefiltered LS
  a: [1.0, -1.8933743083893226, 0.8973880280996682]
  b: [0.0, 0.010993388387682185, -0.007297674241771606]
  natural_frequency_hz: 1.0359032295214974
  damping: 0.8317001040209256
  continuous:
    num: [0.8222930889156218, 39.201413176644174]
    den: [1.0, 10.827581662148845, 42.35263890548305]
    feedthrough: -0.0048251673425654526
  degree_selection:
    criterion: validation simulation MSE
    scores:
      0:
        pred_mse: 0.0006144082225855537
        sim_mse: 3.2537094223812995
      1:
        pred_mse: 0.0006106691884737198
        sim_mse: 2.599883273174825
      2:
        pred_mse: 0.0006075888574923643
        sim_mse: 2.624759757713798
      3:
        pred_mse: 0.0006083623283393855
        sim_mse: 2.704364047994602
      4:
        pred_mse: 0.0006086451971145113
        sim_mse: 2.6970168963025256
metrics:
  fit:
    mse_arx10: 6.501589453953647e-05
    mse_reduced: 0.0009337570213978849
    mse_hammerstein: 0.0005832429173910401
    sim_mse_arx10: 0.015230360606671963
    sim_mse_reduced: 0.1072638584650615
    sim_mse_hammerstein: 2.5203103080061657
    n_samples: 1024
  validation:
    mse_arx10: 7.449584925687333e-05
    mse_reduced: 0.0009887359092931054
    mse_hammerstein: 0.0006106691884737198
    sim_mse_arx10: 0.03917116337829452
    sim_mse_reduced: 0.04659787514880381
    sim_mse_hammerstein: 2.599883273174825
    n_samples: 1024
notes: []
excitation:
  seed: 1
  n_samples: null
  n_sines: null
  band_hz: null
  offset_pct: null
  amplitude_pct: null
