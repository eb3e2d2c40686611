"""`pomona ros check` and `pomona ros build-tf2`: what they say about /tf, and the hint for a missing tf2 type."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from pomona.cli.main import app

pytestmark = pytest.mark.ros


@pytest.mark.tf2
def test_check_reports_tf_and_build_tf2_is_idempotent():
    """With tf2_msgs built, `check` says /tf is available and `build-tf2` changes nothing."""
    res = CliRunner().invoke(app, ["ros", "check"])
    assert res.exit_code == 0, res.output
    assert "ROS 2 front ends available" in res.output and "/tf and /tf_static: available (tf2_msgs)" in res.output
    import subprocess
    import sys
    from pathlib import Path

    pomona = Path(sys.executable).with_name("pomona")
    out = subprocess.run([str(pomona), "ros", "build-tf2"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "tf2_msgs already installed" in out.stdout, out.stdout + out.stderr


def test_a_missing_tf2_type_names_the_build_command():
    """A tf2_msgs type that does not import points to `pomona ros build-tf2`; other packages to their wheel."""
    from pomona.ros.runtime import RosUnavailable
    from pomona.ros.wire import rclpy_type

    with pytest.raises(RosUnavailable, match="pomona ros build-tf2"):
        rclpy_type("tf2_msgs/msg/NoSuchMessage")
    with pytest.raises(RosUnavailable, match="ros-jazzy-sensor-msgs wheel"):
        rclpy_type("sensor_msgs/msg/NoSuchMessage")
