# Tuning set for robust HAIC's options at the robot's small epsilon (docs/tuning.md has
# the protocol, the selection rule fixed before the run, and the outcome). Everything as
# tuning_robust_haic.yaml (seed 1000, the tasks drawn as robustness.yaml's, the same six
# cells, 120 s, the pose rule) but eps = 0.005, where the robot parks near enough to the
# goal for the pose rule to judge the options (at 0.05 it parks 13 cm beside it and fails
# 35 of 36 runs whatever they are), and where the frontier search runs robust HAIC
# (robustness_frontier.yaml). One option at a time around the preset, the others kept;
# beside the four of tuning_robust_haic.yaml, the two constants that file left out:
# o_T_margin (0.15 rad) and eps_adapt_tau (2 s).
extends: tuning_robust_haic.yaml
description: "Tuning set (seed 1000): robust HAIC's options at eps 0.005, one at a time around the preset, on 6 robustness cells"
controllers:
  - type: robust_haic         # the preset
    params: {eps: 0.005}
  - type: robust_haic
    params: {eps: 0.005}
    grid: {clear_rate_on_switch: [false]}
  - type: robust_haic
    params: {eps: 0.005}
    grid: {hysteresis: [1.0, 4.0]}    # 1: the thesis' single threshold
  - type: robust_haic
    params: {eps: 0.005}
    grid: {eps_adapt: [0.0, 40.0]}    # 0: the thesis' fixed eps
  - type: robust_haic
    params: {eps: 0.005}
    grid: {continuous_o_T: [false]}
  - type: robust_haic
    params: {eps: 0.005}
    grid: {o_T_margin: [0.05, 0.3]}   # rad past pi/2
  - type: robust_haic
    params: {eps: 0.005}
    grid: {eps_adapt_tau: [1.0, 4.0]} # s
