# A policy trained here beside the thesis' HAIC, judged by the robustness suite's rules
# (docs/gymnasium.md). The policy is linear, a = W (x, y, cos θ, sin θ, 1): ten weights
# found by CMA-ES on haic_mj/CodyPose-v0, the ideal unicycle, 30 s episodes of the suite's
# task distribution at seed 2000, which no evaluation uses (python examples/train_cma.py
# --generations 300 --tasks 16 --popsize 10: 112 s CPU). Here it meets the suite's own
# seeds (seed: 0) on MuJoCo Cody, every cell of robustness.yaml, 120 s, the same tasks as
# HAIC (common random numbers). A linear feedback cannot stabilise a nonholonomic pose
# (Brockett; thesis §2-2): this one does not hold still at the goal, and the table in
# docs/gymnasium.md says how far that leaves it from HAIC.
description: "A linear policy trained with CMA-ES on CodyPose-v0 beside HAIC alg2 (eps 0.05) on the robustness suite, on Cody"
extends: robustness.yaml
controllers:
  - type: policy
    label: cma linear
    params:
      linear: [[-1.824, -0.1276, 2.189, 0.1294, -1.977], [-0.4975, 2.333, 0.2596, -1.771, -0.0576]]
  - type: haic
    label: haic alg2
    params: {eps: 0.05}
report:
  primary: [cma linear, haic alg2]
