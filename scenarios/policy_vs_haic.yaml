# Policies trained here beside the thesis' HAIC, judged by the robustness suite's rules
# (docs/gymnasium.md). Both were found by CMA-ES (examples/train_cma.py) on
# haic_mj/CodyPose-v0, the ideal unicycle, the suite's task distribution at seed 2000,
# which no evaluation uses:
# - cma mlp: one tanh layer of 8 units, 58 weights; 60 s episodes, a cost that pays for
#   parking (--near 1 --miss-cost 100): python examples/train_cma.py --policy mlp
#   --hidden 8 --generations 500 --tasks 10 --popsize 16 --seconds 60 --near 1
#   --miss-cost 100 (649 s CPU);
# - cma linear: a = W (x, y, cos θ, sin θ, 1), ten weights; 30 s episodes, the return
#   alone: --generations 300 --tasks 16 --popsize 10 (112 s CPU).
# Here they meet the suite's own seeds (seed: 0) on MuJoCo Cody, every cell of
# robustness.yaml, 120 s, the same tasks as HAIC (common random numbers). Both are smooth
# static feedbacks, which cannot make a nonholonomic pose asymptotically stable (Brockett;
# thesis §2-2); docs/gymnasium.md has their tables against HAIC and the deployable MPC.
description: "Policies trained with CMA-ES on CodyPose-v0 (an 8-unit MLP, a linear one) beside HAIC alg2 (eps 0.05) on the robustness suite, on Cody"
extends: robustness.yaml
controllers:
  - type: policy
    label: cma mlp
    params:
      mlp:
        hidden: [[-0.8154, -1.228, 1.639, -1.128, 1.826], [-0.9177, -2.262, 1.639, -0.3099, -1.631], [-0.6741, 0.09869, 1.737, 3.771, -0.5286], [2.575, -0.5616, -0.4921, -2.559, -5.383], [-0.653, -0.5863, -0.6582, -0.4597, 2.76], [1.618, 3.033, -1.711, -4.549, 0.102], [0.02497, -3.628, 2.146, 1.126, -1.382], [0.7518, -0.4544, -1.192, -1.061, 4.529]]
        out: [[-0.09695, 2.141, 1.3, 3.134, 0.08369, -4.645, -0.2182, -2.366, 0.5152], [1.33, 0.2657, 0.439, 0.2412, 1.617, 0.4283, -0.7175, 1.894, -4.075]]
  - type: policy
    label: cma linear
    params:
      linear: [[-1.824, -0.1276, 2.189, 0.1294, -1.977], [-0.4975, 2.333, 0.2596, -1.771, -0.0576]]
  - type: haic
    label: haic alg2
    params: {eps: 0.05}
report:
  primary: [cma mlp, haic alg2]
