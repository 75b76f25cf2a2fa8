# Numerics study, suite part (docs/numerics.md; issue 23): do the robustness suite's
# outcomes depend on the physics timestep and the integrator? Every disturbance class of
# robustness.yaml at medium and hard (and nominal), 20 seeds, each seed its own drawn task
# and disturbance draws, for HAIC alg2 and robust HAIC, on a grid of the MuJoCo plant's
# numerics. The reference is 1 ms implicitfast; today's model is 2 ms implicitfast. The
# arena part (numerics_arena.yaml) found 2 and 4 ms Euler equivalent there and every 5 and
# 10 ms setting not, so this part grids 1, 2 and 4 ms: a setting must pass both. The
# margins are docs/numerics.md's, declared before the arena part ran; none was revised
# for this part. Everything but the numerics is robustness.yaml's: this file extends it
# and picks its cells.
extends: robustness.yaml      # its plant, starts, 20 seeds, sensor, stop rule and suite
description: "Numerics: HAIC alg2 and robust HAIC on 25 robustness cells (medium, hard, nominal) x 20 seeds, timestep 1/2/4 ms x implicitfast/Euler"
controllers:
  - type: haic
    label: haic alg2
    params: {eps: 0.05}
  - type: robust_haic
    params: {eps: 0.05}
grid:
  plant.timestep: [0.001, 0.002, 0.004]
  plant.integrator: [implicitfast, Euler]
cells: ["nominal:none", "*:medium", "*:hard"]   # every suite cell but the mild ones
report:
  figures: [numerics]         # figures/numerics.md: each setting against 1 ms, per cell
  primary: null               # the settings are what is compared, not two controllers
