# Tuning set for the deployable MPC's goal region under thesis_arena.yaml's tighter rule
# (docs/tuning.md has the protocol and the outcome). The region was chosen for the arena,
# whose goals must be held to |x| < 1 cm, |theta| < 0.05 rad, |v| < 5 mm/s,
# |omega| < 0.02 rad/s for 2 s: this file asks the same of tasks drawn as in
# robustness.yaml (a start 0.7-1.45 m from z5, any bearing, any heading; the arena's
# starts are its goals, 0.71-1.41 m apart), from seed 1000, which no reported scenario
# uses. One attempt per run, ended once the rule has held (or at the arena's 90 s).
description: "Tuning set (seed 1000): mpc_deployable's goal region under the arena's rule (|x| < 1 cm), random starts around z5"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: mpc_deployable
    grid: {rho_stop: [0.002, 0.005, 0.01]}   # m; shipped 0.005
starts:                       # drawn as robustness.yaml's, from another seed
  type: random
  around_goal:
    distance: {uniform: [0.7, 1.45]}   # m
    bearing: {uniform: [-pi, pi]}      # rad: from the goal, any side
    heading: {uniform: [-pi, pi]}      # rad: facing any way
repeats: 20
seed: 1000                    # the tuning set: no reported scenario uses seed >= 1000
goals: [[0, 0, 0]]            # z5, the arena centre
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}   # as thesis_arena.yaml
stop:                         # thesis_arena.yaml's rule
  rule: tolerance
  x_tol: 0.01                 # m   (|y| is left out, as in the arena)
  theta_tol: 0.05             # rad
  v_tol: 0.005                # m/s
  omega_tol: 0.02             # rad/s
  hold: 2.0                   # s
  timeout: 90                 # s
record:
  enabled: false
