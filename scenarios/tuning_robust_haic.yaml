# Tuning set for robust HAIC's options (docs/tuning.md has the protocol, the selection
# rule fixed before the run, and the outcome). The tasks are drawn as in robustness.yaml
# (a start 0.7-1.45 m from z5, any bearing, any heading; 120 s; the pose rule), but from
# seed 1000, which no reported scenario uses. At the suite's eps = 0.05, one option at a
# time around the preset (RobustHAICParams: clear_rate_on_switch on, hysteresis 2,
# eps_adapt 20, continuous_o_T on), the others kept. The cells are
# those the remedies are for: the stale rate (kidnap, push, goal change), the chatter of
# the switch (sensor noise, outliers; the hysteresis' price: a push after arrival), the
# arctan branch flip (every start, nominal).
description: "Tuning set (seed 1000): robust HAIC's options, one at a time around the preset, on 6 robustness cells"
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
  - type: robust_haic         # the preset
    params: {eps: 0.05}
  - type: robust_haic
    params: {eps: 0.05}
    grid: {clear_rate_on_switch: [false]}
  - type: robust_haic
    params: {eps: 0.05}
    grid: {hysteresis: [1.0, 4.0]}    # 1: the thesis' single threshold
  - type: robust_haic
    params: {eps: 0.05}
    grid: {eps_adapt: [0.0, 40.0]}    # 0: the thesis' fixed eps
  - type: robust_haic
    params: {eps: 0.05}
    grid: {continuous_o_T: [false]}
repeats: 6                    # seeds per cell (sized by a timing cut: docs/tuning.md)
report:
  figures: []
suite:                        # robustness.yaml's definitions of these cells
  nominal:
    none: []
  kidnap:
    hard:   [{type: kidnap, at: {uniform: [50, 60]}, offset: [-0.6, -0.6, 2.5], spread: [0.05, 0.05, 0.2]}]
  push:
    hard:   [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [3.75, 6.25]}], duration: 0.2}]
  goal_change:
    hard:   [{type: goal_change, at: {uniform: [10, 20]}, goal: [-1.0, -1.0, pi]}]
  sensor_noise:
    hard:   [{type: sensor, noise: 1.0e-4}]
  outliers:
    hard:   [{type: sensor, outlier_prob: 0.1, outlier_size: 0.2}]
