# A starter scenario, written by `haic-mj init`. Run it with
#     haic-mj run FILE
# (the results go to results/<its name>/) and change what you like: every key is
# validated, and a typo or a value out of range is an error naming the file, the line and
# what is allowed. The shipped scenarios (`haic-mj list`) show every feature;
# `haic-mj components` lists every controller, plant and disturbance with its parameters,
# defaults and units.
description: "My first scenario: HAIC beside the polar pose controller on the ideal unicycle"

# The robot: `unicycle` (the exact ideal unicycle of thesis chapter 4) or `mujoco`
# (Cody in MuJoCo: wheels that can slip, a drivetrain deadband; thesis chapter 5).
plant: {type: unicycle}
dt: 0.1                     # control period T, s

# Controllers to compare. Each entry is one controller; `params` sets its parameters and
# every value list in `grid` multiplies it into variants (here HAIC with two epsilons).
# `type` is a built-in name, a plugin's entry point, or a dotted path such as
# `my_package.my_module:MyController`.
controllers:
  - type: haic
    params: {kappa_mu: 1.0}      # the thesis' default gains; try kappa_u, kappa_r, ...
    grid:
      eps: [1.0e-3, 1.0e-2]      # switching threshold of the top layer
  - type: polar                  # Astolfi's classical pose controller, for comparison

# Where the runs start (global x, y, θ): an arc around the goal, z0 = [cos φ, sin φ, φ],
# here every 45 degrees (5 starts); or `type: poses` with a list `poses: [[x, y, θ], ...]`.
starts:
  type: arc
  phi_from_deg: 0
  phi_to_deg: 180
  phi_step_deg: 45
goals: [[0, 0, 0]]          # driven in order; `laps: n` repeats the list
repeats: 1                  # runs per start, each with its own random seed
seed: 0

# Pose sensor: white noise of this variance on x, y and θ (thesis 4-5); 0 is exact.
sensor:
  sigma_n: 0.0

# When an attempt ends: `converged` (the thesis' rule), `tolerance` (held for `hold`
# seconds: how a robot moves on to its next goal) or `duration` (always `timeout`).
stop:
  rule: converged
  timeout: 120              # s

# Disturbances for every variant, e.g. a kidnap 30 s in:
#   disturbances:
#     - {type: kidnap, at: 30, offset: [0.2, -0.1, 0.5]}
disturbances: []

record:
  enabled: true             # time series in record.npz (and for --rerun save)
