# hil batch configs/batch/mu-sweep.yaml --out DIR: the observers against the clutch friction coefficient,
# with the paper's design and with 10x pressure-state gains (README "Batch runs")
name: mu-sweep
scenarios: [paper-torque-error]
variations: [[mu_low], [], [mu_high]]
configs:  # the paper's design (block-diagonal P, eps 0.5 rad/s), not the bench's default robust observer
  paper-gains: {observer: {robust_design: blockdiag, boundary_layer: fixed}}
  strong-gains: {observer: {robust_design: blockdiag, boundary_layer: fixed, p11_scale: 10}}
duration_s: 10
