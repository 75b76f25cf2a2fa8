# Robustness frontiers: for seven disturbance classes with one scalar magnitude, the
# magnitude at which each controller's success rate falls below 95 % and below 50 %
# (docs/frontiers.md), on the task distribution of robustness.yaml.
#
# The task, drawn as robustness.yaml draws it: MuJoCo Cody with the motion-capture sensor;
# each run (seed) starts 0.7 to 1.45 m from the goal z5 = (0, 0, 0), the arena centre, in
# any direction, facing any way (uniform; the arena's five trajectories start 0.71 to
# 1.41 m from their goals). Every controller sees the same draws for the same seed. A run
# *reached* its goal when the whole pose held the tolerance over its final 2 s: position
# error sqrt(x^2 + y^2) < 2 cm and |theta| < 0.1 rad, at rest; the search counts that. The
# thesis' rule (y left out, |x| < 2 cm) is kept beside it in runs.csv (reached_thesis_rule).
#
# Controllers: HAIC Alg. 2 and robust HAIC at eps = 0.005, the robot's other epsilon (5-2),
# and polar as in robustness.yaml. Not eps = 0.05: judged by the whole pose it parks 11 to
# 17 cm beside the goal undisturbed (nominal, seeds 0-3 of this task: 1 of 4 runs reached,
# for HAIC and robust HAIC alike), so every one of its frontiers would read "fails at the
# mild end". At eps = 0.005, seeds 0-7: HAIC reached 6 of 8, robust HAIC 7 of 8, each miss
# 2.3 to 2.4 cm from the goal; polar 4 of 4 (seeds 0-3). So for both HAIC variants the 95 % level
# may well lie below every range: an undisturbed miss rate, not a frontier.
#
# The search: a scan of 6 magnitudes over each range (its ends included) before any
# bisection, so a success rate that comes back beyond a failure is seen (on the previous,
# single-task design HAIC's kidnap success went 8/8, 4/8, 1/8, then 8/8 again from 0.75 m
# on) and flagged non-monotone; the frontier is the first failure from the mild end. 8 seeds a probe; a bracket end gets more (16, 32) until its
# Wilson 95 % interval excludes the level, at most 32. Each bracket end is then run again
# on the same seeds 1.5 x as long: where its verdict changes, the frontier is flagged
# time-limited (it measures the run length, not the controller).
#
# Run lengths. Kidnap and push strike at a drawn 50 to 60 s, after settling: as in
# robustness.yaml, nominal on 20 tuning seeds no reported run uses (--set seed=1000), the
# slowest controller here, HAIC at eps = 0.005, held the tolerance from 48.8 s at the latest.
# Each of their runs ends `settle` seconds after the latest time the disturbance can
# fire: push 60 s (120 s runs; the check 150 s), kidnap 90 s (150 s runs; the check 195 s),
# since the robot is put down up to 2 m away, beyond the 1.45 m the drawn starts take
# 48.8 s to settle from. The other five act from the start and keep the 120 s timeout
# (the check: 180 s).
#
# The kidnap's range ends where the arena does: the robot is put down towards the corner
# (-1.5, -1.5), m metres along the diagonal, so at 2 m it lands about 1.41 m from the centre
# along each axis (plus its 2 cm settling error and the 2 cm spread), inside the 3 m x 3 m
# arena's border tape (inner edge at 1.475 m); the corner itself is 2.12 m away. The
# bound is the arena, not a result: whether every controller fails before it is what the
# search reports ("beyond range" where one still passes at 2 m).
#
# The paper's MPC is left out: on Cody it holds the tolerance in none of robustness.yaml's
# nominal runs, so each of its frontiers would read "fails at the mild end".
description: "Robustness frontiers: 7 disturbance magnitudes scanned and bisected to the 95 % and 50 % success levels on robustness.yaml's drawn tasks, HAIC alg2 and robust HAIC (eps 0.005), polar on Cody"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: haic
    label: haic alg2
    params: {eps: 0.005}      # the thesis' robot epsilon with the smaller y offset (5-2)
  - type: robust_haic
    params: {eps: 0.005}
  - type: polar
    params: {rho_stop: 0.01}  # as robustness.yaml: a 1 cm goal region against the spin
starts:                       # each seed its own start, as robustness.yaml
  type: random
  around_goal:
    distance: {uniform: [0.7, 1.45]}   # m
    bearing: {uniform: [-pi, pi]}      # rad: from the goal, any side
    heading: {uniform: [-pi, pi]}      # rad: facing any way
seed: 0
goals: [[0, 0, 0]]            # z5, the arena centre
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}   # as thesis_arena.yaml
stop:
  rule: duration
  timeout: 120                # s: the classes that act from the start (kidnap, push: settle)
  rho_tol: 0.02               # m      position error sqrt(x^2 + y^2): the whole pose
  x_tol: 0.02                 # m      the thesis rule's bound (y left out), shown beside it
  theta_tol: 0.1              # rad
  v_tol: 0.01                 # m/s
  omega_tol: 0.05             # rad/s
  hold: 2.0                   # s, at the end of the run
record:
  enabled: false
report:
  figures: [frontier]
frontier:
  seeds_per_probe: 8
  max_seeds: 32               # a bracket end's seeds, topped up 8 -> 16 -> 32
  levels: [0.95, 0.5]
  scan: 6                     # magnitudes spread over each range before bisecting
  max_probes: 12              # per controller and class: the scan and 6 bisection points
  tolerance: 0.05             # stop when the bracket is narrower than 5 % of the range
  settle: 60                  # s after the latest firing time (kidnap, push)
  classes:
    floor:                    # factor on the floor's sliding friction (tyres 0.8)
      disturbance: {type: friction, scale: $m}
      range: [0.01, 1.0]
      worse: decreasing
      log: true
    push:                     # sideways impulse at 50-60 s over 0.2 s, N·s; Cody is 2.3 kg
      disturbance: {type: push, at: {uniform: [50, 60]}, impulse: [0, $m], duration: 0.2}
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
    kidnap:                   # picked up at 50-60 s, put down m metres towards (-1.5, -1.5)
      disturbance: {type: kidnap, at: {uniform: [50, 60]}, offset: ["-$m/sqrt(2)", "-$m/sqrt(2)", 0], spread: [0.02, 0.02, 0.1]}
      range: [0, 2.0]         # the arena's end along the diagonal (above)
      settle: 90              # s: the longest kidnap is farther than any drawn start
