name: er20_c10
description: EFORT ER20-C10, 6-axis industrial robot, 20 kg payload, 0.08 mm repeatability
source: >-
  The paper Kinematic Calibration of Industrial Robots Based on Distance Information Using a
  Hybrid Identification Method, Table 1. The paper gives no controller joint limits; the limits
  below are the joint ranges its Section 4 samples calibration poses from.
convention: mdh   # Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(z, theta[i]) Trans(z, d[i])
units: {length: mm, angle: deg}
joints: [j1, j2, j3, j4, j5, j6]
mdh:              # row i (joint i) holds alpha[i-1], a[i-1], theta[i], d[i]
  alpha: [0, 90, 0, -90, 90, -90]
  a:     [0, 166.605, -782.27, -138.826, 0, 0]
  theta: [0, -90, 0, 0, 0, 0]
  d:     [504, 0, 0, 761.35, 0, 125]
limits:
  min: [-30, -50, -45, -100, -90, -360]
  max: [90, 50, 90, 100, 90, 360]
base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}
tool: {x: 0, y: 0, z: 0}
