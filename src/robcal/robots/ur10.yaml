name: ur10
description: Universal Robots UR10 (CB series), 6-axis collaborative arm
source: >-
  Standard-DH model of P. Corke's Robotics Toolbox (roboticstoolbox-python models.DH.UR10, Universal
  Robots' published values), rewritten in MDH form. robcal's tests check its forward kinematics
  against that model. Axes 2, 3 and 4 are parallel.
convention: mdh
units: {length: mm, angle: deg}
joints: [shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2, wrist_3]
mdh:
  alpha: [0, 90, 0, 0, 90, -90]
  a:     [0, 0, -612, -572.3, 0, 0]
  theta: [0, 0, 0, 0, 0, 0]
  d:     [127.3, 0, 0, 163.941, 115.7, 92.2]
limits:
  min: [-360, -360, -360, -360, -360, -360]
  max: [360, 360, 360, 360, 360, 360]
base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}
tool: {x: 0, y: 0, z: 0}
