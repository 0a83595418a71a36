name: puma560
description: Unimation PUMA 560, 6-axis arm
source: >-
  Standard-DH model of P. Corke's Robotics Toolbox (roboticstoolbox-python models.DH.Puma560),
  rewritten in MDH form (alpha and a shift one row down; no trailing link transform since
  a6 = alpha6 = 0). robcal's tests check its forward kinematics against that model.
convention: mdh
units: {length: mm, angle: deg}
joints: [j1, j2, j3, j4, j5, j6]
mdh:
  alpha: [0, 90, 0, -90, 90, -90]
  a:     [0, 0, 431.8, 20.3, 0, 0]
  theta: [0, 0, 0, 0, 0, 0]
  d:     [671.83, 0, 150.05, 431.8, 0, 0]
limits:
  min: [-160, -45, -225, -110, -100, -266]
  max: [160, 225, 45, 170, 100, 266]
base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}
tool: {x: 0, y: 0, z: 0}
