# The actuator model scheduled by the transmission oil temperature on CAN (PT_TransStatus), README "Oil temperature":
# hil identify --sensor none --oil-temps-degC 20,80,120 --out DIR (DIR/model.yaml; phi per point from the multisine or
# the staircase, whichever matches the plant's map better: staircase at 20 degC). Top level: the 80 degC model, numerically
# configs/actuator_model.yaml (the fixed reference predictor); oil_temperature_schedule: 20, 80, 120 degC with residuals.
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
arx: &id001
  na: 10
  nb: 10
  u_offset_pct: 60.0
  a: [1.0, -2.08031407348575, 1.895132659374577, -1.1881614485495873, 0.6422708140382422, -0.30154508760767235,
    0.12511413345722386, -0.02552321143688498, -0.04249761387454173, 0.07731561703691228, -0.0705863566356345]
  b: [0.0, 8.063662607793495, -69.10860208154736, 268.39064708929646, -619.9723615762238, 939.3809840779548, -968.9328975550121,
    681.0163010634335, -314.9551622792095, 87.1501997085754, -11.029707606089467]
reduced: &id002
  a: [1.0, -1.4424336399711355, 0.5710105290415264]
  b: [0.0, 0.0008529280319784505, 0.010589898380800045]
  natural_frequency_hz: 6.568674099163594
  damping: 0.6788439629758174
  hankel_singular_values: [498.0535569388379, 349.13892424924484, 164.90384435763397, 52.571788494540264, 19.17551482264996,
    1.5542314108703459, 1.2201222781421042, 0.009758075497602856, 0.0057384742280020004, 0.0036798067580425618]
  band_singular_values: [0.06051442243318124, 0.01352375909426437, 0.004540494767447571, 0.004209676966199672, 0.003279408960151288,
    0.0016250812439136959, 0.0006060346867372632, 0.00018927771039080023, 0.00010027918597014267, 1.057200269552944e-07]
  band_hz: 10.0
  method: balanced truncation with band-limited Gramians (0-10 Hz)
  in_band_max_rel_error: 0.09345378489460114
  check_hz: 6.0
  continuous:
    num: [-1.5896812362863397, 146.37565730476936]
    den: [1.0, 56.94341051608461, 1706.7100879790767]
    feedthrough: 0.0032311766214045573
hammerstein: &id003
  degree: 4
  poly: [-2.3676525385190035e-07, 3.780470322348088e-05, -0.001134901572750423, -0.04646564305234553, 2.6350223510103867]
  duty_range_pct: [35.612055533214466, 95.0]
  play_halfwidth_pct: 0.0
  normalisation: mean of phi over the fitting data = 1
  method: Steiglitz-McBride prefiltered LS
  phi_source: multisine
  a: [1.0, -1.494530191038647, 0.6169081656514036]
  b: [0.0, 0.0011496186126817118, 0.008915942764935365]
  natural_frequency_hz: 6.292614246088634
  damping: 0.61085442268206
  continuous:
    num: [-1.2691443990830353, 125.47379044477833]
    den: [1.0, 49.24948405613018, 1573.2656165226722]
    feedthrough: 0.002496055927174296
  degree_selection:
    criterion: validation simulation MSE
    scores:
      0:
        pred_mse: 0.0024019356579160875
        sim_mse: 0.06253043930033629
      1:
        pred_mse: 0.0020888155088097647
        sim_mse: 0.026536755531516812
      2:
        pred_mse: 0.002112475127422798
        sim_mse: 0.028272146390549553
      3:
        pred_mse: 0.002055322570028274
        sim_mse: 0.025053826058000408
      4:
        pred_mse: 0.002035547981604127
        sim_mse: 0.02380039743197441
metrics: &id004
  fit:
    mse_arx10: 0.002280725386646665
    mse_reduced: 0.003731374809910165
    mse_hammerstein: 0.002692628139626011
    sim_mse_arx10: 0.07603850151980832
    sim_mse_reduced: 0.08804257060771742
    sim_mse_hammerstein: 0.02927753413137004
    n_samples: 1024
  validation:
    mse_arx10: 0.0018890489696028999
    mse_reduced: 0.0027601936781508686
    mse_hammerstein: 0.002035547981604127
    sim_mse_arx10: 0.05506010001053996
    sim_mse_reduced: 0.06364672185614259
    sim_mse_hammerstein: 0.02380039743197441
    n_samples: 1024
notes: &id005 []
excitation: &id006
  seed: 1
  n_samples: 1024
  n_sines: 50
  band_hz: [0.0, 10.0]
  offset_pct: 65.0
  amplitude_pct: 30.0
  phases: random
  line_amplitudes: pink
  model_u_offset_pct: 60.0
source: &id007
  scenario: identification
  bus: lockstep virtual
  oil_temp_degC: 80.0
steady_state: &id008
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
    arx10: 0.0972966849331156
    reduced: 0.15575633396720132
    hammerstein: 0.037485131850470844
  error_at_75_90_pct:
    '75':
      arx10: -0.1331
      reduced: -0.2707
      hammerstein: -0.0959
    '90':
      arx10: -0.3299
      reduced: -0.6052
      hammerstein: -0.1021
oil_temperature_schedule:
  reference_oil_temp_degC: 80.0
  rule: every point's predictor runs on the duty; the prediction is their outputs interpolated linearly in oil temperature
    between the neighbouring points, clamped at the ends
  points:
  - oil_temp_degC: 20.0
    format: tcc-hil actuator model
    version: 1
    sample_time_s: 0.01
    arx:
      na: 10
      nb: 10
      u_offset_pct: 60.0
      a: [1.0, -2.8320833490349417, 3.330515642937282, -2.2937467616749685, 1.2541986360229878, -0.6227342124961283,
        0.021505487669292053, 0.40420993678318723, -0.36473866406507177, 0.15326386017948823, -0.03528469075064807]
      b: [0.0, 1.4149034643610805, -11.14603276261851, 39.69529528266347, -83.87621053960095, 115.96348668447514,
        -108.86984703475717, 69.48681383930038, -29.127962164702495, 7.298268508432573, -0.8368534279908671]
    reduced:
      a: [1.0, -1.7965342212048614, 0.8369822325551471]
      b: [0.0, -0.0027666094769882577, 0.00735777648199909]
      natural_frequency_hz: 3.3504645855214203
      damping: 0.42265794998887396
      hankel_singular_values: [36.20349242312341, 24.331451450802064, 11.861967167244488, 1.592836449150301, 0.3848027447305044,
        0.0688356052021931, 0.05375364885280774, 0.03143625392811341, 0.019013977213893102, 0.00033138192838581067]
      band_singular_values: [0.1076520824908413, 0.04859691589467128, 0.004825706134506383, 0.0025665670617200393,
        0.00221885145289999, 0.0011131435612475383, 0.00010532582395754218, 9.959327024450187e-06, 1.4302398014700988e-06,
        1.1535280156547423e-07]
      band_hz: 10.0
      method: balanced truncation with band-limited Gramians (0-10 Hz)
      in_band_max_rel_error: 0.06938147271280469
      check_hz: 6.0
      continuous:
        num: [-0.8599941463484557, 49.30169675778289]
        den: [1.0, 17.946005696620418, 445.2767655248088]
        feedthrough: 0.002786387811319942
    hammerstein:
      degree: 4
      poly: [-4.599748070328403e-07, 0.00010068305857424199, -0.007257109568368147, 0.206671759210397, -1.2918009796671939]
      duty_range_pct: [40.0, 90.0]
      play_halfwidth_pct: 0.0
      normalisation: mean of phi over the fitting data = 1
      method: 'phi: LS fit of the steady-state staircase; linear part: Steiglitz-McBride prefiltered LS on the multisine,
        unit static gain'
      phi_source: staircase
      a: [1.0, -1.8404737785349183, 0.878947406500382]
      b: [0.0, -0.00141004447148177, 0.005047877654069807]
      natural_frequency_hz: 3.2285316523759047
      damping: 0.31803616880043045
      continuous:
        num: [-0.5654705360893363, 38.40417496089631]
        den: [1.0, 13.018433511822794, 413.759303412673]
        feedthrough: 0.001736270727158932
      degree_selection:
        criterion: validation simulation MSE
        scores:
          0:
            pred_mse: 0.0019165036626556929
            sim_mse: 0.4780979262253128
            static_cv_rms: 0.7034216500733507
          1:
            pred_mse: 0.0016960576750340605
            sim_mse: 0.2722128842499292
            static_cv_rms: 0.14049715649710023
          2:
            pred_mse: 0.001664358539169331
            sim_mse: 0.24836919953885528
            static_cv_rms: 0.12359878903224324
          3:
            pred_mse: 0.0016454118043381465
            sim_mse: 0.22907969187786648
            static_cv_rms: 0.09681601228044757
          4:
            pred_mse: 0.001640131673095994
            sim_mse: 0.22631790449282632
            static_cv_rms: 0.09474202554961332
      static_experiment:
        duty_pct: [40.0, 42.5, 45.0, 47.5, 50.0, 52.5, 55.0, 57.5, 60.0, 62.5, 65.0, 67.5, 70.0, 72.5, 75.0, 77.5,
          80.0, 82.5, 85.0, 87.5, 90.0, 90.0, 87.5, 85.0, 82.5, 80.0, 77.5, 75.0, 72.5, 70.0, 67.5, 65.0, 62.5,
          60.0, 57.5, 55.0, 52.5, 50.0, 47.5, 45.0, 42.5, 40.0]
        pressure_bar: [-1.16455, -1.02585, -0.88315, -0.73155, -0.5728, -0.41535, -0.2323, -0.11035, -0.0405, -0.0026,
          0.5671, 0.7803, 1.0846, 1.486, 1.92495, 2.42615, 2.9241, 3.4787, 3.9962, 4.4979, 4.972, 5.009, 4.31115,
          3.8428, 3.3124, 2.76905, 2.28995, 1.8085, 1.40195, 1.0174, 0.68515, 0.39685, 0.2009, 0.0848, 0.03415,
          0.0, -0.5053, -0.6197, -0.7526, -0.8886, -1.02505, -1.16325]
        rms_residual_bar: 0.08810247580169865
    metrics:
      fit:
        mse_arx10: 0.0009470863940259624
        mse_reduced: 0.0022940534141274818
        mse_hammerstein: 0.0018961098728969812
        sim_mse_arx10: 0.3987423821058625
        sim_mse_reduced: 0.4103843810056211
        sim_mse_hammerstein: 0.20201436569712763
        n_samples: 1024
      validation:
        mse_arx10: 0.0008412177715902048
        mse_reduced: 0.0020109480053129183
        mse_hammerstein: 0.001640131673095994
        sim_mse_arx10: 0.39512399076420784
        sim_mse_reduced: 0.3991734743147485
        sim_mse_hammerstein: 0.22631790449282632
        n_samples: 1024
    notes: []
    excitation:
      seed: 1
      n_samples: 1024
      n_sines: 50
      band_hz: [0.0, 10.0]
      offset_pct: 65.0
      amplitude_pct: 30.0
      phases: random
      line_amplitudes: pink
      model_u_offset_pct: 60.0
      staircase:
        levels_pct: [40.0, 42.5, 45.0, 47.5, 50.0, 52.5, 55.0, 57.5, 60.0, 62.5, 65.0, 67.5, 70.0, 72.5, 75.0, 77.5,
          80.0, 82.5, 85.0, 87.5, 90.0, 90.0, 87.5, 85.0, 82.5, 80.0, 77.5, 75.0, 72.5, 70.0, 67.5, 65.0, 62.5,
          60.0, 57.5, 55.0, 52.5, 50.0, 47.5, 45.0, 42.5, 40.0]
        hold_s: 0.5
        ramp_s: 0.2
        average_s: 0.2
        order: up then down, first level approached from below
    source:
      scenario: identification
      bus: lockstep virtual
      oil_temp_degC: 20.0
    steady_state:
      map_duty_pct: [40.0, 41.0, 42.0, 43.0, 44.0, 45.0, 46.0, 47.0, 48.0, 49.0, 50.0, 51.0, 52.0, 53.0, 54.0, 55.0,
        56.0, 57.0, 58.0, 59.0, 60.0, 61.0, 62.0, 63.0, 64.0, 65.0, 66.0, 67.0, 68.0, 69.0, 70.0, 71.0, 72.0, 73.0,
        74.0, 75.0, 76.0, 77.0, 78.0, 79.0, 80.0, 81.0, 82.0, 83.0, 84.0, 85.0, 86.0, 87.0, 88.0, 89.0, 90.0, 91.0,
        92.0, 93.0, 94.0, 95.0, 96.0, 97.0, 98.0, 99.0, 100.0]
      map_pressure_bar: [-1.2244, -1.1612, -1.1047, -1.0421, -0.9775, -0.9186, -0.859, -0.7986, -0.7317, -0.6697,
        -0.6, -0.5364, -0.4722, -0.4001, -0.3342, -0.2613, -0.1938, -0.1252, -0.0551, -0.0202, -0.0074, -0.0027,
        -0.0, 0.0, 0.4078, 0.471, 0.5555, 0.6587, 0.7656, 0.8939, 1.0327, 1.1803, 1.3349, 1.5129, 1.6822, 1.8519,
        2.0435, 2.2396, 2.4372, 2.6358, 2.8344, 3.0479, 3.2589, 3.4655, 3.6841, 3.8927, 4.105, 4.3011, 4.4938, 4.6764,
        4.8757, 5.6535, 5.6678, 5.6701, 5.6702, 5.6702, 5.6702, 5.6702, 5.6702, 5.6702, 5.6702]
      mse:
        arx10: 0.6156481609561136
        reduced: 0.8122473989703424
        hammerstein: 0.04518426766886765
      error_at_75_90_pct:
        '75':
          arx10: -0.0031
          reduced: -0.1493
          hammerstein: 0.0048
        '90':
          arx10: -1.1781
          reduced: -1.4705
          hammerstein: 0.0744
  - oil_temp_degC: 80.0
    format: tcc-hil actuator model
    version: 1
    sample_time_s: 0.01
    arx: *id001
    reduced: *id002
    hammerstein: *id003
    metrics: *id004
    notes: *id005
    excitation: *id006
    source: *id007
    steady_state: *id008
  - oil_temp_degC: 120.0
    format: tcc-hil actuator model
    version: 1
    sample_time_s: 0.01
    arx:
      na: 10
      nb: 10
      u_offset_pct: 60.0
      a: [1.0, -1.702011913093749, 1.1884143531434221, -0.521916900461044, 0.14225544175895033, 0.032438468587849885,
        -0.0703187298433032, 0.09537678118173083, -0.08156688714394679, 0.05270582104830157, -0.050950938696084795]
      b: [0.0, 8.309381208872228, -71.03472446197156, 275.358616544434, -635.1527971655917, 961.2613041963643, -990.4638437534142,
        695.3719757609186, -321.1304752535736, 88.67007283857832, -11.18342878220628]
    reduced:
      a: [1.0, -1.2360179764777333, 0.3957784102379564]
      b: [0.0, 0.00392366985125836, 0.007414686683280547]
      natural_frequency_hz: 7.960599689121697
      damping: 0.9265686565948544
      hankel_singular_values: [764.5015992721751, 451.1021475282688, 216.13207258716963, 64.32759805674517, 21.40523423234652,
        2.024258420695495, 1.8702086628342671, 0.0038294030134523945, 0.0029000501901225353, 0.00028362642616218495]
      band_singular_values: [0.04115048279853778, 0.0051296714500147994, 0.00251928372597284, 0.002249004133150112,
        0.0009780288634526422, 0.0004397051962063414, 0.00022318687875671591, 0.000129195869212316, 3.8841584189286555e-05,
        5.5688810037218484e-08]
      band_hz: 10.0
      method: balanced truncation with band-limited Gramians (0-10 Hz)
      in_band_max_rel_error: 0.05473212073828007
      check_hz: 6.0
      continuous:
        num: [-1.2487550544052584, 169.10788513593286]
        den: [1.0, 91.83409367258427, 2428.1579618641204]
        feedthrough: 0.0013264767934341416
    hammerstein:
      degree: 4
      poly: [1.1619929136665842e-07, -3.741538893863989e-05, 0.004250494613169427, -0.19745837849757988, 4.085246063315402]
      duty_range_pct: [35.612055533214466, 95.0]
      play_halfwidth_pct: 0.0
      normalisation: mean of phi over the fitting data = 1
      method: Steiglitz-McBride prefiltered LS
      phi_source: multisine
      a: [1.0, -1.3004963395544389, 0.46417380890390514]
      b: [0.0, -0.00020679635211380621, 0.011293879607105253]
      natural_frequency_hz: 7.782771525342083
      damping: 0.784751389834334
      continuous:
        num: [-1.9565224987493528, 150.55981733605086]
        den: [1.0, 77.52479135999444, 2368.1301646887214]
        feedthrough: 0.004159872730434824
      degree_selection:
        criterion: validation simulation MSE
        scores:
          0:
            pred_mse: 0.0011753305654304646
            sim_mse: 0.01404479012027793
          1:
            pred_mse: 0.0011197190284660417
            sim_mse: 0.010115890168546379
          2:
            pred_mse: 0.0011179745097304704
            sim_mse: 0.009917398700069429
          3:
            pred_mse: 0.0011128379203338055
            sim_mse: 0.009607244207798005
          4:
            pred_mse: 0.0011308220140829133
            sim_mse: 0.009163196058957013
    metrics:
      fit:
        mse_arx10: 0.0010974079576262022
        mse_reduced: 0.0014069900914120898
        mse_hammerstein: 0.0012499682962538413
        sim_mse_arx10: 0.013062455010570235
        sim_mse_reduced: 0.01358410395451521
        sim_mse_hammerstein: 0.009317220718012763
        n_samples: 1024
      validation:
        mse_arx10: 0.0009786174561792352
        mse_reduced: 0.0013135451578998756
        mse_hammerstein: 0.0011308220140829133
        sim_mse_arx10: 0.012473107939802414
        sim_mse_reduced: 0.013188682195966304
        sim_mse_hammerstein: 0.009163196058957013
        n_samples: 1024
    notes: []
    excitation:
      seed: 1
      n_samples: 1024
      n_sines: 50
      band_hz: [0.0, 10.0]
      offset_pct: 65.0
      amplitude_pct: 30.0
      phases: random
      line_amplitudes: pink
      model_u_offset_pct: 60.0
    source:
      scenario: identification
      bus: lockstep virtual
      oil_temp_degC: 120.0
    steady_state:
      map_duty_pct: [40.0, 41.0, 42.0, 43.0, 44.0, 45.0, 46.0, 47.0, 48.0, 49.0, 50.0, 51.0, 52.0, 53.0, 54.0, 55.0,
        56.0, 57.0, 58.0, 59.0, 60.0, 61.0, 62.0, 63.0, 64.0, 65.0, 66.0, 67.0, 68.0, 69.0, 70.0, 71.0, 72.0, 73.0,
        74.0, 75.0, 76.0, 77.0, 78.0, 79.0, 80.0, 81.0, 82.0, 83.0, 84.0, 85.0, 86.0, 87.0, 88.0, 89.0, 90.0, 91.0,
        92.0, 93.0, 94.0, 95.0, 96.0, 97.0, 98.0, 99.0, 100.0]
      map_pressure_bar: [-1.196, -1.1675, -1.1368, -1.0974, -1.0515, -1.0057, -0.9565, -0.9049, -0.8461, -0.791,
        -0.7287, -0.6718, -0.6139, -0.5488, -0.4893, -0.4231, -0.3617, -0.2993, -0.2296, -0.1641, -0.0962, -0.0175,
        -0.0, 0.0, 0.058, 0.1498, 0.2529, 0.3611, 0.4629, 0.5813, 0.7052, 0.8194, 0.8787, 0.9457, 1.0087, 1.0729,
        1.1445, 1.217, 1.29, 1.3632, 1.4362, 1.5145, 1.5914, 1.6664, 1.7445, 1.819, 1.8943, 1.964, 2.033, 2.0979,
        2.168, 2.4709, 2.4709, 2.4709, 2.4709, 2.4709, 2.4709, 2.4709, 2.4709, 2.4709, 2.4709]
      mse:
        arx10: 0.015714720473748292
        reduced: 0.014246050113553564
        hammerstein: 0.016574197985862765
      error_at_75_90_pct:
        '75':
          arx10: 0.0075
          reduced: -0.0084
          hammerstein: 0.0213
        '90':
          arx10: -0.0071
          reduced: -0.0389
          hammerstein: 0.0491
