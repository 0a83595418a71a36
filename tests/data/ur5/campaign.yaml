# The UR5 subset as one campaign: the first 200 grid poses identify, the 20 random poses validate.
# Measured point = nominal TCP (x_t, y_t, z_t) minus the recorded "target minus actual" deviation.
description: UR5 laser-tracker subset (MIT licence, see LICENSE.txt)
parts:
  - name: grid
    instrument: tracker-position
    file: grid_subset.csv
    columns:
      joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
      position: [x_t, y_t, z_t]
      subtract: [x_dif, y_dif, z_dif]
    units: {joints: deg, length: mm}
    sigma: 0.02
    use: identify
    rows: "2-201"
  - name: random
    instrument: tracker-position
    file: random.csv
    columns:
      joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
      position: [x_t, y_t, z_t]
      subtract: [x_dif, y_dif, z_dif]
    sigma: 0.02
    use: validate
