# Calibration search (docs/calibration.md): a space-filling design over what a real Cody
# adds to the MuJoCo model, each point scored per trajectory against the thesis' own
# counts (5-2: eps = 0.005 reached traj-1..5 in 10, 10, 1, 5, 10 of 10 laps; eps = 0.05
# all 50). Algorithm 2 with both eps, one lap (all five trajectories, the beliefs carried
# from goal to goal as on the robot), 3 seeds (repeats: own sensor-noise streams) per point.
# The arena is thesis_arena.yaml's, written out here (not `extends`) because its sensor
# noise, a key of this design, may not be set in both places.
#
#   nice -n 10 haic-mj run thesis_calibration_search --workers 2   # 256 points
#   haic-mj run thesis_calibration_search --resume results/thesis_calibration_search
#   haic-mj report results/thesis_calibration_search   # figures/calibration.md: ranked
#
# Ranges: models/cody/README.md ("What a real Cody adds"), the drivetrain's from the
# calibration grid (thesis_calibration.yaml) and its first pass.
description: "Calibration search: Alg. 2, eps 0.05/0.005, 1 lap x 3 seeds over a 256-point Sobol design of drivetrain, servo, command resolution, pose latency and noise"
plant:
  type: mujoco
dt: 0.1
controllers:
  - type: haic
    label: haic alg2
    grid:
      eps: [0.05, 0.005]
starts:
  type: poses
  poses: [[0, 0, 0]]        # z5, the arena centre
goals:                      # (5-1), global frame
  - [-0.5, -0.5, pi]        # z1
  - [0.5, 0.5, 0]           # z2
  - [0.5, -0.5, pi/2]       # z3
  - [-0.5, 0.5, -pi/2]      # z4
  - [0, 0, 0]               # z5
laps: 1
repeats: 3
seed: 0
sensor:
  sigma_theta: 9.0e-6       # (3 mrad)^2, thesis_arena's; sigma_xy is the design's
disturbances:
  - {type: sensor}          # the pose latency (design key disturbances.0.latency)
stop:                       # thesis_arena's tolerance rule
  rule: tolerance
  x_tol: 0.01
  theta_tol: 0.05
  v_tol: 0.005
  omega_tol: 0.02
  hold: 2.0
  timeout: 90
design:
  type: sobol
  points: 256
  seed: 7
  keys:
    plant.wheel_frictionloss: [0.08, 0.20]     # N m, breakaway torque of both wheels
    plant.wheel_imbalance: [-0.5, 0.5]         # left x(1-a), right x(1+a)
    plant.caster_friction: [0.0, 0.2]          # rollers that drag
    disturbances.0.latency: [0.2, 1.5]         # periods of 0.1 s, fractions interpolated
    sensor.sigma_xy: [2.5e-7, 4.0e-6]          # m^2: (0.5 mm)^2 .. (2 mm)^2
    plant.wheel_servo_tau: [0.01, 0.1]         # s, first-order lag of the wheel servo
    plant.wheel_speed_resolution: [0.01, 0.1]  # rad/s, command quantum
record:
  enabled: true
  every: 10                 # 1 s: enough for the mechanism flags' 20 s tails
report:
  figures: [calibration]
