# Tuning set for robust HAIC's options (docs/tuning.md has the protocol, the selection
# rule fixed before the run, and the outcome). The tasks are drawn as in robustness.yaml
# (a start 0.7-1.45 m from z5, any bearing, any heading; 120 s; the pose rule), but from
# seed 1000, which no reported scenario uses. At the suite's eps = 0.05, one option at a
# time around the preset (RobustHAICParams: clear_rate_on_switch on, hysteresis 2,
# eps_adapt 20, continuous_o_T on), the others kept. The cells are
# those the remedies are for: the stale rate (kidnap, push, goal change), the chatter of
# the switch (sensor noise, outliers; the hysteresis' price: a push after arrival), the
# arctan branch flip (every start, nominal).
extends: robustness.yaml      # its plant, drawn starts, sensor, stop rule and suite
description: "Tuning set (seed 1000): robust HAIC's options, one at a time around the preset, on 6 robustness cells"
seed: 1000                    # the tuning set: no reported scenario uses seed >= 1000
controllers:
  - type: robust_haic         # the preset
    params: {eps: 0.05}
  - type: robust_haic
    params: {eps: 0.05}
    grid: {clear_rate_on_switch: [false]}
  - type: robust_haic
    params: {eps: 0.05}
    grid: {hysteresis: [1.0, 4.0]}    # 1: the thesis' single threshold
  - type: robust_haic
    params: {eps: 0.05}
    grid: {eps_adapt: [0.0, 40.0]}    # 0: the thesis' fixed eps
  - type: robust_haic
    params: {eps: 0.05}
    grid: {continuous_o_T: [false]}
repeats: 6                    # seeds per cell (sized by a timing cut: docs/tuning.md)
cells: ["nominal:none", "kidnap:hard", "push:hard", "goal_change:hard", "sensor_noise:hard", "outliers:hard"]
report:
  figures: []
  primary: null
