name: borealtc
title: BorealTC — Husky A200 on five outdoor surfaces (LaRocque et al., IROS 2024)
folder: borealtc
loader: borealtc
licence: CC0 1.0
home: https://github.com/norlab-ulaval/BorealTC (folder data/borealtc)
classes: [asphalt, flooring, ice, sandy_loam, snow]
excluded_classes: [mixed]
views:
  pro:
    rate: 6.5
    description: motor currents and wheel speeds at their own 6.5 Hz grid, with derived energy features
  imu:
    rate: 100.0
    description: IMU at 100 Hz with the pro channels attached causally (zero-order hold by default)
feature_sets:
  set_1: {view: pro, columns: [curL, curR, velL, velR]}
  set_2: {view: pro, columns: [curL, curR, velL, velR, Ke1]}
  set_3: {view: pro, columns: [movedir, Ke1]}
  set_7_extra: {view: pro, columns: [movedir, powerL, powerR]}
  set_4: {view: imu, columns: [velL, velR, wx, wy, wz, ax, ay, az]}
  set_5: {view: imu, columns: [curL, curR, velL, velR, wx, wy, wz, ax, ay, az]}
  set_6: {view: imu, columns: [curL, curR, velL, velR, Ke1, wx, wy, wz, ax, ay, az]}
seq_len:
  # window length in rows per view and model: the paper's tuned values (its experiment configs, common.seq_len)
  pro: {cnn: 8, rnn: 7, transformer: 7, mamba: 7}
  imu: {cnn: 80, rnn: 80, transformer: 40, mamba: 70}
constants:
  wheel_radius:
    value: 0.13
    unit: m
    source: "BorealTC code, utils/constants.py (HuskyConstants.ugv_wr); the ROS value 0.1651 m is not used"
  gear_ratio:
    value: 78.71
    unit: "1"
    source: "BorealTC code, utils/constants.py (HuskyConstants)"
  armature_resistance:
    value: 0.46
    unit: ohm
    source: "BorealTC code, utils/constants.py (HuskyConstants, Reina 2016 + manufacturer specs)"
  back_emf_constant:
    value: 0.04488
    unit: V·s/rad
    source: "BorealTC code, utils/constants.py: Ke = 0.141/π"
  no_load_current:
    value: 1.35
    unit: A
    source: "BorealTC code, utils/constants.py (HuskyConstants)"
  effective_track:
    value: 1.1
    unit: m
    source: "BorealTC code, utils/constants.py: effective (slip) track Bs"
