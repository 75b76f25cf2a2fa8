# Robustness frontiers (issue 11): for each disturbance class with one scalar magnitude,
# the magnitude at which a controller's success rate falls below 95 % and below 50 %,
# found by bisection (docs/frontiers.md), on the robustness suite's task.
#
# The task of robustness.yaml: MuJoCo Cody with the motion-capture sensor, one goal from
# the arena centre z5 to z2 = (0.5, 0.5, 0); success = the tolerance below holds over the
# run's final 2 s. 60 s instead of 90: undisturbed, every controller here holds the
# tolerance from about 27 s on (HAIC alg2, measured), so sudden disturbances (kidnap,
# push) fire at 30 s, after settling, and leave 30 s to recover. The rest act from 0 s.
#
# MPC is left out: on Cody it reaches the goal in none of robustness.yaml's runs, not even
# undisturbed, so each of its frontiers would read "fails at the mild end" after the
# first round, for 112 runs at about 3 ms per control period (a quarter of the run time).
description: "Robustness frontiers: 7 disturbance magnitudes bisected to the 95 % and 50 % success levels, HAIC alg2, robust HAIC, polar on Cody"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: haic
    label: haic alg2
    params: {eps: 0.05}       # the thesis' robot epsilon (5-2), as robustness.yaml
  - type: robust_haic
    params: {eps: 0.05}
  - type: polar
    params: {rho_stop: 0.01}  # as robustness.yaml: a 1 cm goal region against the spin
starts:
  type: poses
  poses: [[0, 0, 0]]
seed: 0
goals: [[0.5, 0.5, 0]]
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}   # as thesis_arena.yaml
stop:
  rule: duration
  timeout: 60
  x_tol: 0.02                 # m      (y is left out, as everywhere: HAIC keeps a y offset)
  theta_tol: 0.1              # rad
  v_tol: 0.01                 # m/s
  omega_tol: 0.05             # rad/s
  hold: 2.0                   # s, at the end of the run
record:
  enabled: false
report:
  figures: [frontier]
frontier:
  seeds_per_probe: 8          # 8/8 is the only rate >= 95 %: the 95 % level is "every seed"
  levels: [0.95, 0.5]
  max_probes: 8               # per controller and class
  tolerance: 0.05             # stop when the bracket is narrower than 5 % of the range
  classes:
    floor:                    # factor on the floor's sliding friction (tyres 0.8)
      disturbance: {type: friction, scale: $m}
      range: [0.01, 1.0]
      worse: decreasing
      log: true
    push:                     # sideways impulse at 30 s over 0.2 s, N·s; Cody is 2.3 kg
      disturbance: {type: push, at: 30, impulse: [0, $m], duration: 0.2}
      range: [0, 20]
    sensor_noise:             # extra white noise, standard deviation σ on x, y (m) and θ (rad)
      disturbance: {type: sensor, noise: "$m**2"}
      range: [1.0e-4, 0.3]
      log: true
    latency:                  # frames delayed by m control periods of 0.1 s
      disturbance: {type: sensor, latency: $m}
      range: [0, 30]
      integer: true
    deadband:                 # wheel breakaway torque on both wheels, N·m (model: 0.05)
      disturbance: {type: drivetrain, frictionloss: [$m, $m]}
      range: [0.05, 1.5]
    weak_wheel:               # right wheel servo gain scale
      disturbance: {type: drivetrain, gain: [1.0, $m]}
      range: [0.02, 1.0]
      worse: decreasing
    kidnap:                   # picked up at 30 s and put down m metres away, towards (-0.6, -0.8)
      disturbance: {type: kidnap, at: 30, offset: ["-0.6*$m", "-0.8*$m", 0], spread: [0.02, 0.02, 0.1]}
      range: [0, 1.5]
