# Thesis 5-2 on the calibrated Cody model (docs/calibration.md): the arena of
# thesis_arena.yaml (10 laps, z1..z5) with Algorithm 2 only, as on the robot, on the
# drivetrain chosen from the calibration map (scenarios/thesis_calibration.yaml): wheel
# breakaway torque 0.14 N·m on average, the right wheel's 1.4x, the left's 0.6x
# (wheel_imbalance 0.4: 0.196 and 0.084 N·m, damping likewise). FITTED to the thesis'
# reported outcome, not measured on a robot. It is the closest point of the map, not a
# reproduction: eps = 0.05 reaches every goal and eps = 0.005 fails all 10 traj-4 attempts,
# by another mechanism than the thesis' (theta creeps through the deadband with the top
# layer switched off, mu_r' = 0; docs/calibration.md), and reaches all 10 of traj-3. Per
# trajectory that is the opposite of the thesis (traj-3 1/10, traj-4 5/10: 36/50).
extends: thesis_arena.yaml
description: "Thesis 5-2 on the calibrated drivetrain (breakaway 0.14 N·m, L/R 0.6x/1.4x): Alg. 2, eps 0.05/0.005, 10 laps"
plant:
  type: mujoco
  wheel_frictionloss: 0.14    # N·m, both wheels before the imbalance
  wheel_imbalance: 0.4        # left x0.6, right x1.4 (breakaway torque and damping)
controllers:
  - type: haic
    label: haic alg2
    grid:
      eps: [0.05, 0.005]
report:
  figures: [arena, calibration, thesis]   # thesis: Figures 5-5, 5-7 to 5-11, its counts beside
