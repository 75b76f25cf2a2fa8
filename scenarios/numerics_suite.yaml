# Numerics study, suite part (docs/numerics.md; issue 23): do the robustness suite's
# outcomes depend on the physics timestep and the integrator? Every disturbance class of
# robustness.yaml at medium and hard (and nominal), 20 seeds, each seed its own drawn task
# and disturbance draws, for HAIC alg2 and robust HAIC, on a grid of the MuJoCo plant's
# numerics. The reference is 1 ms implicitfast; today's model is 2 ms implicitfast. The
# arena part (numerics_arena.yaml) found 2 and 4 ms Euler equivalent there and every 5 and
# 10 ms setting not, so this part grids 1, 2 and 4 ms: a setting must pass both. The
# margins are docs/numerics.md's, declared before the arena part ran; none was revised
# for this part. Everything but the numerics is robustness.yaml's, copied because extends
# cannot drop its mild levels.
description: "Numerics: HAIC alg2 and robust HAIC on 25 robustness cells (medium, hard, nominal) x 20 seeds, timestep 1/2/4 ms x implicitfast/Euler"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: haic
    label: haic alg2
    params: {eps: 0.05}
  - type: robust_haic
    params: {eps: 0.05}
grid:
  plant.timestep: [0.001, 0.002, 0.004]
  plant.integrator: [implicitfast, Euler]
starts:                       # as robustness.yaml: each seed its own start
  type: random
  around_goal:
    distance: {uniform: [0.7, 1.45]}   # m
    bearing: {uniform: [-pi, pi]}      # rad
    heading: {uniform: [-pi, pi]}      # rad
repeats: 20                   # replicates: each its own task and draws
seed: 0                       # robustness.yaml's seeds: the same tasks as the suite
goals: [[0, 0, 0]]
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}
stop:                         # robustness.yaml's rule: the whole pose over the final 2 s
  rule: duration
  timeout: 120
  rho_tol: 0.02
  x_tol: 0.02
  theta_tol: 0.1
  v_tol: 0.01
  omega_tol: 0.05
  hold: 2.0
record:
  enabled: false              # runs.csv holds what the comparison needs
report:
  figures: [numerics]         # figures/numerics.md: each setting against 1 ms, per cell
suite:                        # robustness.yaml's medium and hard levels (a test keeps them equal)
  nominal:
    none: []
  kidnap:                     # picked up at 50-60 s and put down elsewhere (both plants)
    medium: [{type: kidnap, at: {uniform: [50, 60]}, offset: [0.3, -0.3, 1.0], spread: [0.05, 0.05, 0.2]}]
    hard:   [{type: kidnap, at: {uniform: [50, 60]}, offset: [-0.6, -0.6, 2.5], spread: [0.05, 0.05, 0.2]}]
  push:                       # sideways shove at 50-60 s, 0.2 s, size +-25 %; Cody is 2.3 kg
    medium: [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [1.5, 2.5]}], duration: 0.2}]
    hard:   [{type: push, at: {uniform: [50, 60]}, impulse: [0, {uniform: [3.75, 6.25]}], duration: 0.2}]
  goal_change:                # the goal moves mid-drive, at 10-20 s
    medium: [{type: goal_change, at: {uniform: [10, 20]}, goal: [-0.5, 0.1, "pi/2"]}]
    hard:   [{type: goal_change, at: {uniform: [10, 20]}, goal: [-1.0, -1.0, pi]}]
  floor:                      # the whole floor is slippery (tyre friction 0.8 nominally)
    medium: [{type: friction, scale: 0.2}]
    hard:   [{type: friction, scale: 0.08}]
  patch:                      # a low-friction patch over the goal, r = 0.3 m, its centre drawn
    medium: [{type: friction, patches: [{center: [{uniform: [-0.15, 0.15]}, {uniform: [-0.15, 0.15]}], radius: 0.3, friction: 0.08}]}]
    hard:   [{type: friction, patches: [{center: [{uniform: [-0.15, 0.15]}, {uniform: [-0.15, 0.15]}], radius: 0.3, friction: 0.03}]}]
  deadband:                   # wheel breakaway torque, N·m (model: 0.05)
    medium: [{type: drivetrain, frictionloss: [0.2, 0.2]}]
    hard:   [{type: drivetrain, frictionloss: [0.4, 0.4]}]
  weak_wheel:                 # right wheel servo gain scale
    medium: [{type: drivetrain, gain: [1.0, 0.4]}]
    hard:   [{type: drivetrain, gain: [1.0, 0.15]}]
  caster:                     # front caster jammed by dirt (thesis 5-1)
    medium: [{type: caster, which: front, friction: 0.6}]
    hard:   [{type: caster, which: front, friction: 1.0}]
  sensor_noise:               # extra white noise on x, y, θ: std 1 mm, 3 mm, 1 cm (and rad)
    medium: [{type: sensor, noise: 1.0e-5}]
    hard:   [{type: sensor, noise: 1.0e-4}]
  outliers:                   # motion-capture glitches
    medium: [{type: sensor, outlier_prob: 0.05, outlier_size: 0.1}]
    hard:   [{type: sensor, outlier_prob: 0.1, outlier_size: 0.2}]
  dropout:                    # lost Wi-Fi frames: the last one is held
    medium: [{type: sensor, dropout_prob: 0.3}]
    hard:   [{type: sensor, dropout_prob: 0.6}]
  latency:                    # periods of 0.1 s
    medium: [{type: sensor, latency: 3}]
    hard:   [{type: sensor, latency: 6}]
