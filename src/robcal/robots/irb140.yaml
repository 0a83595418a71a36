name: irb140
description: ABB IRB 140, 6-axis industrial robot, 6 kg payload
source: >-
  Standard-DH model of P. Corke's Robotics Toolbox (roboticstoolbox-python models.DH.IRB140, from
  the ABB product specification), rewritten in MDH form. robcal's tests check its forward
  kinematics against that model.
convention: mdh
units: {length: mm, angle: deg}
joints: [j1, j2, j3, j4, j5, j6]
mdh:
  alpha: [0, -90, 0, -90, 90, -90]
  a:     [0, 70, 360, 0, 0, 0]
  theta: [0, 0, 0, 0, 0, 0]
  d:     [352, 0, 0, 380, 0, 65]
limits:
  min: [-180, -100, -220, -200, -120, -400]
  max: [180, 100, 60, 200, 120, 400]
base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}
tool: {x: 0, y: 0, z: 0}
