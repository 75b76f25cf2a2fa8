# The example plugins together on MuJoCo Cody: the Aicardi et al. (1995) pose controller
# drives from the arena centre to z2 and on to z3 (thesis_arena.yaml's poses), and from
# 3 s on a steady wind from the south (+y, world frame) pushes the chassis. At z2 (heading
# 0) it blows across the wheels and the tyres hold the robot; at z3 (heading pi/2) it
# blows along them and rolls the robot on past the goal until the law pushes back. The law
# has no integral action, so where the robot settles moves with the wind: compare runs.csv's
# x_end with a run without it (`--set disturbances=[]`).
# Needs the haic-mj-examples package installed (see its README).
description: "Aicardi (1995) on MuJoCo Cody in a steady wind: centre -> z2 -> z3, 12 s per goal"
plant: {type: mujoco}
dt: 0.1
controllers:
  - type: aicardi
    # Cody's wheels reach about 1 m/s at the rim (models/cody/README.md); bound the input
    # below that. The common scale keeps the path (see the controller's docstring) and
    # the periods it acts in are counted in runs.csv's sat_periods column.
    params: {v_max: 0.4, omega_max: 2.0, e_stop: 0.005}
starts:
  type: poses
  poses: [[0, 0, 0]]        # z5, the arena centre
goals:
  - [0.5, 0.5, 0]           # z2
  - [0.5, -0.5, pi/2]       # z3
repeats: 2                  # two seeds of the sensor noise
seed: 0
sensor: {sigma_xy: 2.5e-7, sigma_theta: 9.0e-6}   # motion capture, as thesis_arena.yaml
disturbances:
  - {type: wind, at: 3.0, force: [0.0, 1.5]}       # N, world frame: a breeze from the south
stop:
  rule: duration            # every goal gets its 12 s, so a run is 24 s of simulated time
  timeout: 12
  x_tol: 0.02
  theta_tol: 0.1
  v_tol: 0.01
  omega_tol: 0.05
  hold: 2.0
record:
  enabled: true
