# Thesis section 3-3, (3-27) and (3-28): from z = [0, 1, 0] at rest plain AIC's action
# gradient is exactly zero, so the robot never moves; HAIC's top layer turns it.
description: "Thesis 3-3: AIC never leaves z=[0,1,0]; HAIC from the same start converges"
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: aic
  - type: haic
    params: {eps: 1.0e-3}
starts:
  type: poses
  poses: [[0, 1, 0]]
goals: [[0, 0, 0]]
metrics:
  conv_y_tol: 0.01          # the thesis rule omits y, so this start would count as converged at t=0
stop:
  rule: duration
  timeout: 200
  y_tol: 0.01               # and so would "reached": AIC rests 1 m beside the goal
record:
  enabled: true
report:
  figures: [timeseries]
