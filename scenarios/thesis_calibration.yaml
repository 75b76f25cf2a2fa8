# Calibration study (docs/calibration.md): where on a grid of the physical parameters the
# thesis names (5-1, 5-2) does the MuJoCo model give the thesis' chapter-5 outcome?
# Thesis: Algorithm 2 reached 50/50 goals with eps = 0.05 and 36/50 with eps = 0.005,
# the failures in traj-3 (1/10: heading never settles) and traj-4 (5/10: stalled on a
# stale mu_r'); traj-1, 2, 5 10/10.
# Grid: the wheels' breakaway torque (N·m, both wheels), how unequal the two wheels are
# (wheel_imbalance a: left x(1-a), right x(1+a)), and omni rollers that drag
# (caster_friction, sliding friction of both casters). One lap has all five
# trajectories; 3 seeds (repeats: own sensor-noise streams) per grid point.
# `haic-mj report DIR` draws the map (figures/calibration_map.png) and writes its table.
extends: thesis_arena.yaml
description: "Calibration map: Alg. 2, eps 0.05/0.005, 1 lap x 3 seeds over breakaway torque x L/R imbalance x caster drag"
controllers:
  - type: haic
    label: haic alg2
    grid:
      eps: [0.05, 0.005]
grid:
  plant.wheel_frictionloss: [0.14, 0.16, 0.18]
  plant.wheel_imbalance: [-0.4, -0.2, 0.0, 0.2, 0.4]
  plant.caster_friction: [0.0, 0.15]
laps: 1
repeats: 3
record:
  enabled: false            # the map needs runs.csv only; the signatures are in
                            # thesis_arena_calibrated's record
report:
  figures: [calibration]
