# The Aicardi et al. (1995) pose controller beside the built-in polar controller
# (Astolfi 1999) on the ideal unicycle, from the thesis' half circle of starts every 15
# degrees (13 starts, the goal behind the robot in every one). Both laws work in polar
# coordinates; Aicardi's is smooth and picks the direction of travel from cos α in every
# period, Astolfi's fixes it once. Needs the haic-mj-examples package installed (see the
# README); without it, write the dotted path haic_mj_examples.aicardi:Aicardi.
description: "Aicardi (1995) vs polar (Astolfi 1999) on the unicycle, 13 starts of the thesis half circle"
plant: {type: unicycle}
dt: 0.1
controllers:
  - type: aicardi
  - type: polar
starts:
  type: arc
  phi_from_deg: 0
  phi_to_deg: 180
  phi_step_deg: 15
goals: [[0, 0, 0]]
stop:
  rule: converged           # the thesis' rule: |x|, |v cos θ|, |θ|, |ω| below 1e-3
  timeout: 60
record:
  enabled: true
