"""ROS 2 surface classification with a surfclass bundle on onnxruntime (see `surfclass_ros.node`)."""
