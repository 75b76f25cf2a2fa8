# Thesis chapter 5 (5-1, 5-2; Figures 5-5 to 5-11): Cody in a 3 m x 3 m arena, start at
# z5, goals z1 -> z2 -> z3 -> z4 -> z5, 10 laps (50 goal attempts), HAIC with
# eps in {0.05, 0.005} as Algorithm 2 (beliefs carried over a goal change, as on the
# robot) and as Algorithm 3 (re-initialised), on the MuJoCo model with the drivetrain
# resistance on and a motion-capture-like pose sensor. An extra variant, not in the
# thesis: the deployable MPC (docs/mpc-deployable.md), the baseline an engineer would run.
description: "Thesis 5-2: HAIC (Alg. 2 and 3, eps 0.05/0.005) and a deployable MPC drive MuJoCo Cody z1..z5, 10 laps (Fig. 5-5..5-8)"
plant:
  type: mujoco              # models/cody/scene.xml; drivetrain_resistance on by default
dt: 0.1                     # T of the thesis
controllers:
  - type: haic
    label: haic alg2
    grid:
      eps: [0.05, 0.005]
  - type: haic
    label: haic alg3
    params: {reset_on_goal: true}
    grid:
      eps: [0.05, 0.005]
  - type: mpc_deployable    # extra, not in the thesis: the paper's MPC with a goal region
starts:
  type: poses
  poses: [[0, 0, 0]]        # z5, the arena centre
goals:                      # (5-1), global frame
  - [-0.5, -0.5, pi]        # z1
  - [0.5, 0.5, 0]           # z2
  - [0.5, -0.5, pi/2]       # z3
  - [-0.5, 0.5, -pi/2]      # z4
  - [0, 0, 0]               # z5
laps: 10
seed: 0
sensor:
  # OptiTrack-like: about 0.5 mm and 3 mrad standard deviation (assumed; the thesis gives
  # no figure). Variances: (5e-4 m)^2 and (3e-3 rad)^2.
  sigma_xy: 2.5e-7
  sigma_theta: 9.0e-6
stop:
  rule: tolerance           # the next goal is sent once the robot has settled ...
  x_tol: 0.01               # m   (|y| is left out: HAIC keeps a y offset, section 3-4)
  theta_tol: 0.05           # rad
  v_tol: 0.005              # m/s
  omega_tol: 0.02           # rad/s
  hold: 2.0                 # s
  timeout: 90               # s   ... or when this attempt has had its time
record:
  enabled: true
  every: 1
report:
  figures: [arena]
