name: kedzierski-6w
title: Kędzierski et al. — skid-steer robot, 6-wheel configuration, 10 indoor surfaces (EAAI 2026)
folder: kedzierski
loader: kedzierski
licence: CC BY-NC 4.0
home: https://data.mendeley.com/datasets/j73s4z6mnv (raw ROS bags); processed export from the authors' repository lukasz-kedzierski/surface-classification, commit 92fbbae
classes: [artificial_grass, ceramic_tiles, eva_foam_tiles, foam_underlayment, laminate_flooring, linoleum, long_carpet, osb, pvc_foamboard, short_carpet]
excluded_classes: []
views:
  imu:
    rate: 100.0
    description: uniform 100 Hz grid on the IMU clock; servo load and speed linearly interpolated onto it
feature_sets:
  set_1: {view: imu, columns: [wheel_angular_velocity.1, wheel_angular_velocity.2, wheel_angular_velocity.3, wheel_angular_velocity.4, wheel_angular_velocity.5, wheel_angular_velocity.6, wheel_load.1, wheel_load.2, wheel_load.3, wheel_load.4, wheel_load.5, wheel_load.6]}
  set_2: {view: imu, columns: [wheel_angular_velocity.1, wheel_angular_velocity.2, wheel_angular_velocity.3, wheel_angular_velocity.4, wheel_angular_velocity.5, wheel_angular_velocity.6, wheel_load.1, wheel_load.2, wheel_load.3, wheel_load.4, wheel_load.5, wheel_load.6, estimated_power.1, estimated_power.2, estimated_power.3, estimated_power.4, estimated_power.5, estimated_power.6]}
  set_3: {view: imu, columns: [robot_omega, estimated_power.1, estimated_power.2, estimated_power.3, estimated_power.4, estimated_power.5, estimated_power.6]}
  set_4: {view: imu, columns: [wheel_angular_velocity.1, wheel_angular_velocity.2, wheel_angular_velocity.3, wheel_angular_velocity.4, wheel_angular_velocity.5, wheel_angular_velocity.6, linear_acceleration.x, linear_acceleration.y, linear_acceleration.z, angular_velocity.x, angular_velocity.y, angular_velocity.z]}
  set_5: {view: imu, columns: [wheel_angular_velocity.1, wheel_angular_velocity.2, wheel_angular_velocity.3, wheel_angular_velocity.4, wheel_angular_velocity.5, wheel_angular_velocity.6, wheel_load.1, wheel_load.2, wheel_load.3, wheel_load.4, wheel_load.5, wheel_load.6, linear_acceleration.x, linear_acceleration.y, linear_acceleration.z, angular_velocity.x, angular_velocity.y, angular_velocity.z]}
  set_6: {view: imu, columns: [wheel_angular_velocity.1, wheel_angular_velocity.2, wheel_angular_velocity.3, wheel_angular_velocity.4, wheel_angular_velocity.5, wheel_angular_velocity.6, wheel_load.1, wheel_load.2, wheel_load.3, wheel_load.4, wheel_load.5, wheel_load.6, estimated_power.1, estimated_power.2, estimated_power.3, estimated_power.4, estimated_power.5, estimated_power.6, linear_acceleration.x, linear_acceleration.y, linear_acceleration.z, angular_velocity.x, angular_velocity.y, angular_velocity.z]}
seq_len:
  # window length in rows per view and model: the paper's tuned values (its experiment configs, common.seq_len)
  imu: {cnn: 150, rnn: 100, transformer: 90, mamba: 90}
loader_options:
  kinematics: 6W
  wheels: 6
  surface_names:
    laminate_flooring: [1_Panele, 'Laminate flooring']
    short_carpet: [2_Wykladzina_czarna, 'Carpet (short fibers)']
    long_carpet: [3_Wykladzina_jasna, 'Carpet (long fibers)']
    artificial_grass: [4_Trawa, 'Artificial grass']
    pvc_foamboard: [5_Spienione_PCV, 'PVC foamboard']
    linoleum: [6_Linoleum, Linoleum]
    ceramic_tiles: [7_Plytki_w_sali, 'Ceramic tiles']
    osb: [8_Pusta_plyta, OSB]
    foam_underlayment: [9_podklady, 'Foam underlayment']
    eva_foam_tiles: [10_Mata_ukladana, 'EVA foam tiles']
constants:
  left_wheels:
    value: [1, 3, 5]
    unit: wheel index
    source: "Kędzierski code, src/utils/processing.py: alternating wheel indexing"
  right_wheels:
    value: [2, 4, 6]
    unit: wheel index
    source: "Kędzierski code, src/utils/processing.py: alternating wheel indexing"
fetch:
  # Mendeley Data offers no stable direct file URLs, so `surfclass fetch` prints these instructions. The same
  # source folder serves kedzierski-4w and kedzierski-6w (the loader reads the matching <4W|6W> folders).
  method: manual
  home: https://data.mendeley.com/datasets/j73s4z6mnv/1
  layout: <surface>/<4W|6W>/<bag>.bag, or bagpy's <surface>/<4W|6W>/<bag>/ CSV folders
  instructions: >-
    Mendeley Data offers no stable direct file links. Open {home} in a browser, download the raw ROS 1 bags
    (5.65 GB) and unpack them into {target} so that it holds <surface>/<4W|6W>/<bag>.bag (read with the
    optional rosbags package, `pip install 'surfclass[rosbag]'`) or bagpy's <surface>/<4W|6W>/<bag>/ CSV folders;
    then run `surfclass prepare {name} --source {target}`. Alternatively use the authors' processed export of
    all 669 runs: repository https://github.com/lukasz-kedzierski/surface-classification, commit 92fbbae,
    folder data/train_set (removed from the repository later); put its labels.json and csv/ into {target}.
