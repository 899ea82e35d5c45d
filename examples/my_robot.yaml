# A robot spec: how surfclass reads your own robot's CSV logs.
#   python examples/make_example_logs.py            # writes examples/logs/ (synthetic)
#   surfclass prepare --spec examples/my_robot.yaml
# Unknown keys are errors; every error names this file and the key.

name: my-robot                      # prepared under <workdir>/prepared/my-robot
title: Example differential-drive robot on carpet, tile and wood (synthetic logs)
source: logs                        # relative to this file; --source DIR overrides it
# classes: [carpet, tile, wood]     # optional, alphabetical; default: the labels found, sorted
# exclude: [mixed]                  # optional: labels whose runs are left out

# Streams: one CSV file per run and stream. `file` is a glob relative to the source folder with *
# where runs differ. The FIRST stream's files define the runs: a run is named by its * values joined
# by "/" (here e.g. carpet/2024-05-01_0); every other stream has as many * and is found by them.
streams:
  motors:
    file: "*/*/motors.csv"
    time: t_ms                      # time column (default: time)
    time_unit: ms                   # s (default) | ms | us | ns
    rate: 20                        # Hz; checked in every run against the median time step ...
    rate_tolerance: 0.05            # ... within 5 % (default)
    columns:                        # canonical name: column in the file
      curL: I_left                  # or {column: I_left_mA, scale: 0.001} to convert units
      curR: I_right
      velL: v_left
      velR: v_right
  imu:
    file: "*/*/imu.csv"
    time: stamp                     # no rate: inferred from the median step of the first run
    columns: {wx: gyro_x, wy: gyro_y, wz: gyro_z, ax: acc_x, ay: acc_y, az: acc_z}
    # optional: true                # a missing imu.csv then leaves the run out of the imu view only
    # sep: ";"                      # CSV separator (default ,)

# The label of a run: the folder at `level` of the first stream's path (0 = first folder), or
#   {from: column, stream: motors, column: surface}          a column, constant within a run
#   {from: mapping, file: labels.csv, run_column: run, label_column: label}   a CSV in the source folder
label: {from: folder, level: 0}

# Views: tables of all runs at one rate. `clock` is a stream (its own timestamps and rate) or
# `uniform` (a grid at `rate` Hz). `align` puts other streams onto it: hold (last sample at or before
# each row: causal), linear or spline (interpolation: not causal). Rows are kept where every stream
# has data.
views:
  motors: {clock: motors, window_seconds: 2}   # default window of every model here (default 1 s)
  imu: {clock: imu, align: {motors: hold}}
  # grid: {clock: uniform, rate: 25, align: {motors: hold, imu: linear}}

# Constants of the derived features, recorded with unit and source like the built-in datasets.
constants:
  wheel_radius: {value: 0.05, unit: m, source: "measured (tyre diameter 100 mm)"}
  gear_ratio: {value: 30.0, unit: "1", source: "motor datasheet"}
  armature_resistance: {value: 1.9, unit: ohm, source: "motor datasheet"}
  back_emf_constant: {value: 0.0105, unit: V·s/rad, source: "motor datasheet (1.1 mV/rpm)"}
  no_load_current: {value: 0.12, unit: A, source: "motor datasheet"}
  track: {value: 0.28, unit: m, source: "measured wheel to wheel"}

# Derived features, computed in every view that has their inputs, in this order. Kinds:
#   ke1               currents + speeds (or voltages)   Ke = Σ|U·I| / (I_nl·Σ|U|)
#   motor_voltage     currents + speeds                 U = I·R·sign(ω) + Ke·ω, one per motor
#   electrical_power  currents + speeds (or voltages)   |U|·|I|, one per motor
#   mechanical_power  torque + speed                    P = τ·ω, one per wheel
#   side_mean         columns                           row-wise mean
#   yaw_rate          left + right (column or list)     (mean right − mean left) / track
# With speeds: shaft speed ω = v / wheel_radius · gear_ratio (each factor where that constant is
# defined), constants armature_resistance and back_emf_constant. A `constants: {track: other_name}`
# entry uses another constant for a parameter.
derived:
  - {name: Ke1, kind: ke1, currents: [curL, curR], speeds: [velL, velR]}
  - {name: [powerL, powerR], kind: electrical_power, currents: [curL, curR], speeds: [velL, velR]}
  - {name: movedir, kind: yaw_rate, left: velL, right: velR}

# Feature sets: named input columns of one view.
feature_sets:
  energy: {view: motors, columns: [curL, curR, velL, velR, Ke1]}
  energy_power: {view: motors, columns: [movedir, powerL, powerR, Ke1]}
  energy_imu: {view: imu, columns: [curL, curR, velL, velR, Ke1, wx, wy, wz, ax, ay, az]}
