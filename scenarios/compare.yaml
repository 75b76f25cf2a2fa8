# All controllers on the same starts, plant and metrics: AIC (Algorithm 1), HAIC for both
# thesis epsilons, the nonlinear MPC of Worthmann et al. (2016), the polar-coordinate
# pose controller (Astolfi 1999) and the deployable MPC (the same MPC with a goal region,
# docs/mpc-deployable.md; here 1 mm and 1 mrad, the thesis' convergence bound, instead of
# its 5 mm for Cody: a robot stopped 5 mm off never meets the thesis' 1e-3 rule), with
# their compute time per step beside the quality (timing.csv). Starts: the thesis' half
# circle every 5 degrees (37 starts; every one has the goal behind the robot).
# aic_limit.yaml has the AIC counterexample.
description: "AIC, HAIC (eps 1e-3, 1e-2), MPC, polar and deployable MPC on the same 37 starts: J, t_conv, c_N and compute time"
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: aic
  - type: haic
    grid:
      eps: [1.0e-3, 1.0e-2]
  - type: mpc
  - type: polar
  - type: mpc_deployable
    params: {rho_stop: 0.001, theta_stop: 0.001}
starts:
  type: arc
  phi_from_deg: 0
  phi_to_deg: 180
  phi_step_deg: 5           # 37 starts of the thesis sweep
goals: [[0, 0, 0]]
# The thesis' convergence rule leaves y out, so AIC can "converge" beside the goal:
# read its |y_N| column (and see aic_limit.yaml).
stop:
  rule: converged
  timeout: 120
record:
  enabled: true
report:
  figures: [compare]
