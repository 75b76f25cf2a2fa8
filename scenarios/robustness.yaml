# Robustness suite (thesis 5-2, 5-3: "not robust against large sudden value changes"):
# every disturbance class at three levels, in the manner of the Real-World RL suite's
# mild / medium / hard, for thesis HAIC (Algorithm 2 at both of the robot's epsilons, and
# Algorithm 3), robust HAIC, the deployable MPC (its goal region: docs/tuning.md)
# and polar, on MuJoCo Cody with the motion-capture sensor of thesis_arena.yaml.
#
# The paper's MPC (type: mpc) is left out: undisturbed it held the tolerance in none of
# its runs (0 of 148 in a 4-seed cut of this design), so the suite could not tell how a
# disturbance changes it, and one IPOPT solve per period made it 60 % of the suite's time
# (docs/reproduction.md). compare.yaml measures it against the others.
#
# Seeds are replicates: each run (seed) draws its own task. The start lies 0.7 to 1.45 m
# from the goal, in any direction, facing any way (uniform; the arena's five trajectories
# start 0.71 to 1.41 m from their goals, from every side), and the sudden disturbances
# draw when they strike and how hard. Every controller and every cell sees the same draws
# for the same seed (common random numbers), so controllers are compared seed by seed.
# One goal attempt per run, to the arena centre z5, 120 s. Kidnap and push strike at 50
# to 60 s, after HAIC has settled: nominal, on 20 tuning seeds no reported run uses
# (--set seed=1000), the slowest, HAIC at eps = 0.005, held the tolerance from 48.8 s at
# the latest (polar once took 109.5 s on the reported seeds), leaving 60 s or more to
# recover; a goal change comes at 10 to 20 s, mid-drive; the rest act from the start.
# A run *reached* its goal when the whole pose held the tolerance over its final 2 s:
# position error sqrt(x^2 + y^2) < 2 cm and |theta| < 0.1 rad, at rest. The thesis' rule
# (y left out) is kept beside it in runs.csv (reached_thesis_rule) and the report.
description: "Robustness suite: 12 disturbance classes x 3 levels x 20 seeds (each its own drawn task), HAIC alg2 (two eps)/alg3, robust HAIC, deployable MPC, polar on Cody"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: haic
    label: haic alg2
    params: {eps: 0.05}       # the thesis' robot epsilon that reached all 50 goals (5-2)
  - type: haic
    label: haic alg2 eps=0.005
    params: {eps: 0.005}      # the robot's other epsilon: a smaller y offset, slower (5-2)
  - type: haic
    label: haic alg3
    params: {eps: 0.05, reset_on_goal: true}
  - type: robust_haic
    params: {eps: 0.05}
  - type: mpc_deployable     # the same MPC, stopped by a goal region (docs/mpc-deployable.md)
    # 2 mm: the tuning protocol's pick on seed 1000 (docs/tuning.md), not the class
    # default 5 mm, which was chosen on reported scenarios before the protocol existed
    params: {rho_stop: 0.002}
  - type: polar
    # At the goal, noise makes the polar angle undefined and the pure law spins the robot
    # (controllers/polar.py); a 1 cm goal region, inside which it only turns to θ = 0.
    params: {rho_stop: 0.01}
starts:                       # each seed its own start (scenarios/README.md, starts)
  type: random
  around_goal:
    distance: {uniform: [0.7, 1.45]}   # m
    bearing: {uniform: [-pi, pi]}      # rad: from the goal, any side
    heading: {uniform: [-pi, pi]}      # rad: facing any way
repeats: 20                   # seeds per cell: 3 could not tell 100 % from 44 % (Wilson 95 %)
seed: 0
goals: [[0, 0, 0]]            # z5, the arena centre
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}   # as thesis_arena.yaml
stop:
  rule: duration
  timeout: 120
  rho_tol: 0.02               # m      position error sqrt(x^2 + y^2): the whole pose
  x_tol: 0.02                 # m      the thesis rule's bound (y left out), shown beside it
  theta_tol: 0.1              # rad
  v_tol: 0.01                 # m/s
  omega_tol: 0.05             # rad/s
  hold: 2.0                   # s, at the end of the run
record:
  enabled: false              # 4440 runs; use --set record.enabled=true for the time series
report:
  figures: [robustness]
  # Declared before the run: does robust HAIC's redesign beat the thesis' HAIC it extends?
  primary: [robust_haic, haic alg2]
suite:
  nominal:
    none: []
  kidnap:                     # picked up at 50-60 s and put down elsewhere (both plants)
    mild:   [{type: kidnap, at: {uniform: [50, 60]}, offset: [0.1, 0.0, 0.3], spread: [0.05, 0.05, 0.2]}]
    medium: [{type: kidnap, at: {uniform: [50, 60]}, offset: [0.3, -0.3, 1.0], spread: [0.05, 0.05, 0.2]}]
    hard:   [{type: kidnap, at: {uniform: [50, 60]}, offset: [-0.6, -0.6, 2.5], spread: [0.05, 0.05, 0.2]}]
  push:                       # sideways shove at 50-60 s, 0.2 s, size +-25 %; Cody is 2.3 kg
    mild:   [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [0.375, 0.625]}], duration: 0.2}]
    medium: [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [1.5, 2.5]}], duration: 0.2}]
    hard:   [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [3.75, 6.25]}], duration: 0.2}]
  goal_change:                # the goal moves mid-drive, at 10-20 s
    mild:   [{type: goal_change, at: {uniform: [10, 20]}, goal: [0.0, -0.2, 0.3]}]
    medium: [{type: goal_change, at: {uniform: [10, 20]}, goal: [-0.5, 0.1, "pi/2"]}]
    hard:   [{type: goal_change, at: {uniform: [10, 20]}, goal: [-1.0, -1.0, pi]}]
  floor:                      # the whole floor is slippery (tyre friction 0.8 nominally)
    mild:   [{type: friction, scale: 0.5}]
    medium: [{type: friction, scale: 0.2}]
    hard:   [{type: friction, scale: 0.08}]
  patch:                      # a low-friction patch over the goal, r = 0.3 m, its centre drawn
    mild:   [{type: friction, patches: [{center: [{uniform: [-0.15, 0.15]}, {uniform: [-0.15, 0.15]}], radius: 0.3, friction: 0.2}]}]
    medium: [{type: friction, patches: [{center: [{uniform: [-0.15, 0.15]}, {uniform: [-0.15, 0.15]}], radius: 0.3, friction: 0.08}]}]
    hard:   [{type: friction, patches: [{center: [{uniform: [-0.15, 0.15]}, {uniform: [-0.15, 0.15]}], radius: 0.3, friction: 0.03}]}]
  deadband:                   # wheel breakaway torque, N·m (model: 0.05)
    mild:   [{type: drivetrain, frictionloss: [0.1, 0.1]}]
    medium: [{type: drivetrain, frictionloss: [0.2, 0.2]}]
    hard:   [{type: drivetrain, frictionloss: [0.4, 0.4]}]
  weak_wheel:                 # right wheel servo gain scale
    mild:   [{type: drivetrain, gain: [1.0, 0.7]}]
    medium: [{type: drivetrain, gain: [1.0, 0.4]}]
    hard:   [{type: drivetrain, gain: [1.0, 0.15]}]
  caster:                     # front caster jammed by dirt (thesis 5-1)
    mild:   [{type: caster, which: front, friction: 0.3}]
    medium: [{type: caster, which: front, friction: 0.6}]
    hard:   [{type: caster, which: front, friction: 1.0}]
  sensor_noise:               # extra white noise on x, y, θ: std 1 mm, 3 mm, 1 cm (and rad)
    mild:   [{type: sensor, noise: 1.0e-6}]
    medium: [{type: sensor, noise: 1.0e-5}]
    hard:   [{type: sensor, noise: 1.0e-4}]
  outliers:                   # motion-capture glitches
    mild:   [{type: sensor, outlier_prob: 0.01, outlier_size: 0.05}]
    medium: [{type: sensor, outlier_prob: 0.05, outlier_size: 0.1}]
    hard:   [{type: sensor, outlier_prob: 0.1, outlier_size: 0.2}]
  dropout:                    # lost Wi-Fi frames: the last one is held
    mild:   [{type: sensor, dropout_prob: 0.1}]
    medium: [{type: sensor, dropout_prob: 0.3}]
    hard:   [{type: sensor, dropout_prob: 0.6}]
  latency:                    # periods of 0.1 s
    mild:   [{type: sensor, latency: 1}]
    medium: [{type: sensor, latency: 3}]
    hard:   [{type: sensor, latency: 6}]
