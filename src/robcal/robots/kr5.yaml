name: kr5
description: KUKA KR 5 sixx R650-class 6-axis robot (KR5 model of the Robotics Toolbox)
source: >-
  Standard-DH model of P. Corke's Robotics Toolbox (roboticstoolbox-python models.DH.KR5),
  rewritten in MDH form. Its last standard-DH twist (alpha6 = 180 deg) only turns the flange
  frame; here the flange frame is the MDH frame 6, so a tool point (x, y, z) of the Toolbox model
  is (x, -y, -z) here. robcal's tests check the forward kinematics against that model.
convention: mdh
units: {length: mm, angle: deg}
joints: [j1, j2, j3, j4, j5, j6]
mdh:
  alpha: [0, -90, 0, 90, -90, 90]
  a:     [0, 180, 600, 120, 0, 0]
  theta: [0, 0, 0, 0, 0, 0]
  d:     [400, 0, 0, -620, 0, -115]
limits:
  min: [-155, -180, -15, -350, -130, -350]
  max: [155, 65, 158, 350, 130, 350]
base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}
tool: {x: 0, y: 0, z: 0}
