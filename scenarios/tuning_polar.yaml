# Tuning set for the polar controller's goal region rho_stop (docs/tuning.md has the
# protocol, the selection rule fixed before the run, and the outcome). The tasks are
# drawn as in robustness.yaml (a start 0.7-1.45 m from z5, any bearing, any heading;
# 120 s; the pose rule), but from seed 1000, which no reported scenario uses. The region
# is there for a noisy pose at the goal, where the law's bearing is undefined: the cells
# are nominal and the sensor classes.
extends: robustness.yaml      # its plant, drawn starts, sensor, stop rule and suite
description: "Tuning set (seed 1000): the polar controller's goal region rho_stop on 5 robustness cells"
seed: 1000                    # the tuning set: no reported scenario uses seed >= 1000
controllers:
  - type: polar
    grid: {rho_stop: [0.005, 0.01, 0.02]}   # m; robustness.yaml sets 0.01
repeats: 10                   # seeds per cell (sized by a timing cut: docs/tuning.md)
cells: ["nominal:none", "sensor_noise:hard", "outliers:hard", "dropout:medium", "latency:medium"]
report:
  figures: []
  primary: null
