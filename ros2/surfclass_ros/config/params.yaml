# Parameters of the surface_classifier node (defaults: surfclass_ros.logic.PARAMETERS).
surface_classifier:
  ros__parameters:
    bundle: ""            # a .onnx file exported by surfclass, or a bundle directory (launch: bundle:=...)
    hop: 10               # a prediction every `hop` IMU samples once a window is full
    threads: 1            # onnxruntime intra-op threads (0: its default)
    delay: 0.05           # seconds an IMU sample waits for the joint states of its time (late messages)
    reset_after: 1.0      # stamps jumping back by more than this many seconds (a bag loop) restart the stream
    frame_id: base_link   # frame_id of the published classifications
    reject: true          # publish `unknown` below the bundle's rejection threshold (false for bundles without one)
    smoothing: ""         # "ema[:SECONDS]" or "hmm[:SWITCHES_PER_SECOND]" over consecutive estimates; "" for none
    # bundle channel <- "<joint>/<field>" of sensor_msgs/JointState (field: position, velocity or effort)
    joints:
      curL: left_wheel_joint/effort
      curR: right_wheel_joint/effort
      velL: left_wheel_joint/velocity
      velR: right_wheel_joint/velocity
    # channel = scale x field value: e.g. 1/k_t (A per N·m) for torques, -1.0 for a mirrored wheel
    scales:
      curL: 1.0
      curR: 1.0
      velL: 1.0
      velR: 1.0
