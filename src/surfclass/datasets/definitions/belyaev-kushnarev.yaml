name: belyaev-kushnarev
title: Belyaev–Kushnarev — omnidirectional 3-wheel robot, straight-line runs on four indoor surfaces
folder: belyaev-kushnarev
loader: belyaev-kushnarev
licence: "UNKNOWN (not stated in the sources; check Zenodo record 17165944)"
home: https://zenodo.org/records/17165944 (circle, gray, green, red, square, table .csv); code okushnarev/energy-based-surface-classification
classes: [gray, green, red, table]
excluded_classes: [undefined]
views:
  main:
    rate: 30.0
    description: >-
      straight-line runs (gray, green, red, table .csv; label = file stem), one run per exp_idx block (derived from
      contiguous movedir and set-speed level when absent); time = row / 30 s within the run unless the file has a
      `time` column. 30 Hz is the paper's logging rate; the authors' code assumes 33 rows/s. Kalman filter run over
      whole files before the cut; `_corr` columns from its output.
  trajectories:
    rate: 30.0
    description: >-
      test trajectories (circle, square .csv), kept out of `main`; one run per contiguous block where all three
      wheels are on the same surface (label); rows with disagreeing wheels (`undefined`) dropped. Same channels as
      `main`; Kalman filter run over the whole trajectory file.
feature_sets:
  set_1: {view: main, columns: [m1cur, m2cur, m3cur, m1vel, m2vel, m3vel]}
  set_2: {view: main, columns: [m1cur, m2cur, m3cur, m1vel, m2vel, m3vel, Ke1]}
  set_3: {view: main, columns: [movedir, Ke1]}
  set_4_extra: {view: main, columns: [movedir, m1pow, m2pow, m3pow]}
  kalman_set_1: {view: main, columns: [m1cur_corr, m2cur_corr, m3cur_corr, m1vel_corr, m2vel_corr, m3vel_corr]}
  kalman_set_2: {view: main, columns: [m1cur_corr, m2cur_corr, m3cur_corr, m1vel_corr, m2vel_corr, m3vel_corr, Ke1_corr]}
  kalman_set_3: {view: main, columns: [movedir, Ke1_corr]}
  kalman_set_4_extra: {view: main, columns: [movedir, m1pow_corr, m2pow_corr, m3pow_corr]}
seq_len:
  # window length in rows per view and model: the paper's tuned values (its experiment configs, common.seq_len);
  # trajectories are evaluated with the windows a `main` model was trained on
  main: {cnn: 25, rnn: 30, transformer: 35, mamba: 30}
  trajectories: {cnn: 25, rnn: 30, transformer: 35, mamba: 30}
loader_options:
  trajectory_files: [circle, square]
constants:
  back_emf_constant:
    value: 0.0501
    unit: "V per unit of m{i}vel (units undocumented; rpm in the group's older Robotino data)"
    source: "energy-based-surface-classification, python/step_0_prepare_data.py (C_e)"
  armature_resistance:
    value: 5.3351
    unit: ohm
    source: "energy-based-surface-classification, python/step_0_prepare_data.py (R_a)"
  no_load_current:
    value: 0.17
    unit: A
    source: "energy-based-surface-classification, python/step_0_prepare_data.py (I_nl, 'nominal current')"
  kalman_reset_covariance:
    value: [[9.0, 0.0, 0.0], [0.0, 90000.0, 0.0], [0.0, 0.0, 0.04]]
    unit: "state covariance P0 set on a reset (A², speed², load term²)"
    source: "energy-based-surface-classification, python/utils/kalman_filter.py"
  motor_models:
    unit: "state [signed current, speed, load term], control m{i}setvel, measurement [m{i}cur·sign(m{i}vel), m{i}vel]; one entry per motor 1..3"
    source: "energy-based-surface-classification, data/motor_models.mat (struct motor_model, fields F G H Q R; H cast from uint8)"
    value:
      - F: [[-3.3860052706157816e-05, -1.2448135138916073e-06, -19.41049046988088],
            [0.00027340382572588944, -2.7818655832779133e-05, 96.21670488745904],
            [0.0, 0.0, 1.0]]
        G: [0.0004508435812333982, 0.9549787676833352, 0.0]
        H: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        Q: [[0.0004809157512826365, 0.009293579033469432, -1.0203614630184686e-05],
            [0.009293579033469432, 26.171252901076503, -0.0003735533882579548],
            [-1.0203614630184686e-05, -0.0003735533882579548, 5.355323623543753e-07]]
        R: [[0.004045283302552907, 0.0], [0.0, 29.024707885319497]]
      - F: [[2.206092330934522e-05, -1.4337165847620357e-06, -19.41826160862673],
            [0.00041010558115175553, 2.8793756811138573e-05, 93.36485899928869],
            [0.0, 0.0, 1.0]]
        G: [0.00037465887243529625, 0.9566456813968782, 0.0]
        H: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        Q: [[0.00043114363223575695, 0.010545483899880071, -1.538999697771251e-05],
            [0.010545483899880071, 27.466767194719406, -0.00034579313667157537],
            [-1.538999697771251e-05, -0.00034579313667157537, 4.3648922021522386e-07]]
        R: [[0.0056627065370866096, 0.0], [0.0, 31.40141184355662]]
      - F: [[-3.798578489219241e-05, -6.222466608550102e-07, -19.421456840593283],
            [0.00013525145807767252, -3.498142473493295e-05, 95.30137796936324],
            [0.0, 0.0, 1.0]]
        G: [0.000346423751122018, 0.9559476754527145, 0.0]
        H: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        Q: [[0.00045269342897258326, 0.00923903399683013, 8.908361851373143e-06],
            [0.00923903399683013, 26.660150788314372, -0.00035073494324707616],
            [8.908361851373143e-06, -0.00035073494324707616, 5.677840300207944e-07]]
        R: [[0.0026538915888636144, 0.0], [0.0, 29.643295687019553]]
fetch:
  # `surfclass fetch belyaev-kushnarev`: the six CSV files of Zenodo record 17165944. Their md5 and size are not
  # pinned here: they are read first from the record API (`checksums`), which lists them for every file.
  method: files
  home: https://zenodo.org/records/17165944
  layout: circle.csv, gray.csv, green.csv, red.csv, square.csv, table.csv
  checksums: https://zenodo.org/api/records/17165944
  url: https://zenodo.org/records/17165944/files/{name}?download=1
  files:
    - {name: circle.csv}
    - {name: gray.csv}
    - {name: green.csv}
    - {name: red.csv}
    - {name: square.csv}
    - {name: table.csv}
