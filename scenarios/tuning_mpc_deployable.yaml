# Tuning set for the deployable MPC's constants (docs/tuning.md has the protocol, the
# selection rule fixed before the run, and the outcome). The tasks are drawn as in
# robustness.yaml (a start 0.7-1.45 m from z5, any bearing, any heading; 120 s; the pose
# rule), but from seed 1000, which no reported scenario uses: the constants are chosen
# here and reported on robustness.yaml's seeds 0-19 and thesis_arena's fixed starts.
# One constant at a time around the shipped value (goal region rho_stop 5 mm, confirm 3,
# horizon N = 10); the other two stay shipped. The cells are those the constants are
# meant for: the region (nominal, sensor noise, latency), confirm (outliers, sensor
# noise; its price: a push), the horizon (nominal, push).
description: "Tuning set (seed 1000): mpc_deployable's goal region, confirm and horizon, one at a time, on 5 robustness cells"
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
  - type: mpc_deployable      # shipped: rho_stop 0.005, confirm 3, N 10
  - type: mpc_deployable
    grid: {rho_stop: [0.002, 0.01]}   # m
  - type: mpc_deployable
    grid: {confirm: [1, 5]}           # periods
  - type: mpc_deployable
    grid: {N: [20]}                   # steps (the paper MPC's)
repeats: 6                    # seeds per cell (sized by a timing cut: docs/tuning.md)
report:
  figures: []
suite:                        # robustness.yaml's definitions of these cells, copied, not
                              # picked with cells: (that runs them in the suite's order,
                              # which would reorder runs.csv); a test keeps them equal
  nominal:
    none: []
  outliers:
    hard:   [{type: sensor, outlier_prob: 0.1, outlier_size: 0.2}]
  sensor_noise:
    hard:   [{type: sensor, noise: 1.0e-4}]
  latency:
    medium: [{type: sensor, latency: 3}]
  push:
    medium: [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [1.5, 2.5]}], duration: 0.2}]
