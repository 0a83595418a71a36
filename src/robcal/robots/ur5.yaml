name: ur5
description: Universal Robots UR5 (CB series), 6-axis collaborative arm
source: >-
  Universal Robots' published DH parameters of the UR5 (d1 = 89.159, a2 = -425, a3 = -392.25,
  d4 = 109.15, d5 = 94.65, d6 = 82.3 mm), rewritten in MDH form (alpha and a shift one row down).
  robcal's tests check it against the UR5 laser-tracker data set, whose nominal positions it
  reproduces with a 31 mm tool. Axes 2, 3 and 4 are parallel.
convention: mdh
units: {length: mm, angle: deg}
joints: [shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2, wrist_3]
mdh:
  alpha: [0, 90, 0, 0, 90, -90]
  a:     [0, 0, -425, -392.25, 0, 0]
  theta: [0, 0, 0, 0, 0, 0]
  d:     [89.159, 0, 0, 109.15, 94.65, 82.3]
limits:
  min: [-360, -360, -360, -360, -360, -360]
  max: [360, 360, 360, 360, 360, 360]
base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}
tool: {x: 0, y: 0, z: 0}
