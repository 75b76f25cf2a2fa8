# Thesis 5-2 on the calibrated Cody model (docs/calibration.md): the arena of
# thesis_arena.yaml (10 laps, z1..z5) with Algorithm 2 only, as on the robot, at the best
# point of the calibration search (thesis_calibration_search.yaml: 256 Sobol points, the
# 5 best confirmed over 10 laps, 32 points refined around the best, their 5 best
# confirmed; scored per trajectory against the thesis' counts at eps = 0.005). FITTED to
# the thesis' reported counts, not measured on a robot.
#
# The seed is 1: the search chose the point on seed 0's runs, so this run's noise streams
# are ones the choice never saw (a held-out check, not the selection's own laps).
# Its counts per trajectory match the thesis' (exact tests, docs/calibration.md) but not
# its mechanism: traj-3's theta stalls with n = |mu'_xy| below eps (the wheels creep
# through the breakaway torque and the command quantum), where the robot's n stayed above
# eps, and traj-4 fails with mu_r' = 0, not a stale mu_r'.
extends: thesis_arena.yaml
description: "Thesis 5-2 on the calibrated Cody (search's best point, fitted): Alg. 2, eps 0.05/0.005, 10 laps, held-out seed"
plant:
  type: mujoco
  wheel_frictionloss: 0.1258       # N·m, both wheels before the imbalance
  wheel_imbalance: 0.2433          # left x(1-a), right x(1+a): 0.0952 and 0.1564 N·m
  caster_friction: 0.1153          # rollers that drag
  wheel_servo_tau: 0.04775         # s, first-order lag of the wheel servo's setpoint
  wheel_speed_resolution: 0.03247  # rad/s, wheel-speed command quantum
sensor:
  sigma_xy: 2.894e-06              # m^2: motion-capture noise on x, y, (1.7 mm)^2
  sigma_theta: 9.0e-6              # (3 mrad)^2, thesis_arena's
disturbances:
  - {type: sensor, latency: 0.3219}   # the pose 0.32 periods (32 ms) late
seed: 1
controllers:
  - type: haic
    label: haic alg2
    grid:
      eps: [0.05, 0.005]
report:
  figures: [arena, calibration, thesis]   # thesis: Figures 5-5, 5-7 to 5-11, its counts beside
