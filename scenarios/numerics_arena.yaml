# Numerics study, arena part (docs/numerics.md; issue 23): does Cody's outcome depend on
# the physics timestep and the integrator? HAIC as in thesis_arena (Algorithms 2 and 3,
# eps 0.05 and 0.005), 3 laps x 5 replicates (75 goal attempts per variant), on a grid of the MuJoCo
# plant's numerics. The reference is 1 ms implicitfast; today's model is 2 ms
# implicitfast. The control period stays 0.1 s, which every timestep here divides.
# The margins a cheaper setting must hold are declared in docs/numerics.md, written
# before this scenario was first run.
extends: thesis_arena.yaml
description: "Numerics: HAIC alg2/alg3 x eps 0.05/0.005 on the arena, 3 laps x 5 seeds, timestep 1/2/4/5/10 ms x implicitfast/Euler"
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
grid:
  plant.timestep: [0.001, 0.002, 0.004, 0.005, 0.01]
  plant.integrator: [implicitfast, Euler]
laps: 3
repeats: 5                  # replicates: each its own sensor-noise stream (75 attempts per variant)
record:
  enabled: false            # runs.csv holds what the comparison needs
report:
  figures: [numerics]       # figures/numerics.md: each setting against 1 ms
