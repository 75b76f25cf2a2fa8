# Tuning set for the polar controller's goal region rho_stop (docs/tuning.md has the
# protocol, the selection rule fixed before the run, and the outcome). The tasks are
# drawn as in robustness.yaml (a start 0.7-1.45 m from z5, any bearing, any heading;
# 120 s; the pose rule), but from seed 1000, which no reported scenario uses. The region
# is there for a noisy pose at the goal, where the law's bearing is undefined: the cells
# are nominal and the sensor classes.
description: "Tuning set (seed 1000): the polar controller's goal region rho_stop on 5 robustness cells"
plant: {type: mujoco}
dt: 0.1
starts:                       # drawn as robustness.yaml's, from another seed
  type: random
  around_goal:
    distance: {uniform: [0.7, 1.45]}   # m
    bearing: {uniform: [-pi, pi]}      # rad: from the goal, any side
    heading: {uniform: [-pi, pi]}      # rad: facing any way
seed: 1000                    # the tuning set: no reported scenario uses seed >= 1000
goals: [[0, 0, 0]]            # z5, the arena centre
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}   # as thesis_arena.yaml
stop:                         # robustness.yaml's rule: the whole pose over the final 2 s
  rule: duration
  timeout: 120
  rho_tol: 0.02               # m
  x_tol: 0.02                 # m (the thesis rule, beside it)
  theta_tol: 0.1              # rad
  v_tol: 0.01                 # m/s
  omega_tol: 0.05             # rad/s
  hold: 2.0                   # s
record:
  enabled: false
controllers:
  - type: polar
    grid: {rho_stop: [0.005, 0.01, 0.02]}   # m; robustness.yaml sets 0.01
repeats: 10                   # seeds per cell (sized by a timing cut: docs/tuning.md)
report:
  figures: []
suite:                        # robustness.yaml's definitions of these cells
  nominal:
    none: []
  sensor_noise:
    hard:   [{type: sensor, noise: 1.0e-4}]
  outliers:
    hard:   [{type: sensor, outlier_prob: 0.1, outlier_size: 0.2}]
  dropout:
    medium: [{type: sensor, dropout_prob: 0.3}]
  latency:
    medium: [{type: sensor, latency: 3}]
