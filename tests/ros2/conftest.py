"""The ROS 2 package's logic runs without ROS: its folder on sys.path, and the inference tests' bundles."""

from __future__ import annotations

import sys
from pathlib import Path

#: the ament_python package folder (holding package.xml and the surfclass_ros module)
PACKAGE = Path(__file__).resolve().parents[2] / "ros2" / "surfclass_ros"
sys.path.insert(0, str(PACKAGE))

from tests.inference.conftest import fixture_work, imu_bundle, one_thread  # noqa: E402

__all__ = ["PACKAGE", "fixture_work", "imu_bundle", "one_thread"]
