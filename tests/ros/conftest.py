"""ROS 2 tests: real rclpy + Fast DDS from the ``pomona[ros]`` wheels, in a loopback-only network namespace.

``make test`` runs pytest through ``scripts/isolated`` (``unshare -n``). Every test here
is skipped — with the reason, never silently — when the ROS 2 wheels are not
installed (the Makefile records why their install failed in ``.venv/.ros-unavailable``).
Logs go to a temporary ``ROS_LOG_DIR``; each session, and each test using ``rclpy_context``, uses its own
``ROS_DOMAIN_ID``.
"""

from __future__ import annotations

import itertools
import os
import random
from pathlib import Path

import pytest

from pomona.ros.runtime import ros_available
from tests.io.conftest import header, scan_msg, types  # noqa: F401 — the rosbags message builders, shared

ROOT = Path(__file__).resolve().parents[2]
OK, WHY = ros_available()
if not OK and (ROOT / ".venv" / ".ros-unavailable").is_file():
    WHY += "; the install said: " + (ROOT / ".venv" / ".ros-unavailable").read_text().strip()[-300:]


def _tf2_available() -> tuple[bool, str]:
    """Whether ``tf2_msgs`` (built by pomona ros build-tf2: no wheel exists) works here, and why not."""
    from pomona.ros.wire import tf2_available

    ok, why = tf2_available()
    if not ok and (ROOT / ".venv" / ".tf2-unavailable").is_file():
        why += "; the build said: " + (ROOT / ".venv" / ".tf2-unavailable").read_text().strip()[-300:]
    return ok, why


TF2_OK, TF2_WHY = _tf2_available() if OK else (False, "")


def pytest_collection_modifyitems(config, items):
    """Skip the tests marked ``ros``, with the reason, when rclpy cannot be imported; ``tf2`` ones without tf2_msgs."""
    skip = pytest.mark.skip(reason=f"ROS 2 wheels not installed: {WHY}")
    skip_tf = pytest.mark.skip(reason=f"tf2_msgs not built (pomona ros build-tf2): {TF2_WHY}")
    for item in items:
        if not OK and item.get_closest_marker("ros") is not None:
            item.add_marker(skip)
        elif OK and not TF2_OK and item.get_closest_marker("tf2") is not None:
            item.add_marker(skip_tf)


@pytest.fixture(scope="session", autouse=True)
def ros_environment(tmp_path_factory):
    """A temporary ROS_LOG_DIR and a session-own ROS_DOMAIN_ID (restored afterwards)."""
    saved = {k: os.environ.get(k) for k in ("ROS_LOG_DIR", "ROS_DOMAIN_ID")}
    os.environ["ROS_LOG_DIR"] = str(tmp_path_factory.mktemp("roslog"))
    os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randrange(1, 100))
    yield
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


_TEST_DOMAINS = itertools.count(1)


@pytest.fixture
def rclpy_context(monkeypatch):
    """rclpy initialised for one test in a DDS domain of its own (child nodes inherit it), shut down after it.

    Its own domain: a participant an earlier test left behind (rclpy destroys it only once nothing refers to it)
    would otherwise still serve its latched ``/tf_static`` to this test's nodes — a mount from another robot.
    """
    import gc

    import rclpy

    session = int(os.environ["ROS_DOMAIN_ID"])
    monkeypatch.setenv("ROS_DOMAIN_ID", str(1 + (session + next(_TEST_DOMAINS)) % 200))
    rclpy.init()
    yield rclpy
    if rclpy.ok():
        rclpy.shutdown()
    gc.collect()  # the test's nodes and their participant go now, not at some later collection


@pytest.fixture(scope="session")
def follow_bag(tmp_path_factory) -> Path:
    """A 6 s closed-loop following run (follow-yard, seed 3): /scan, /odom, /tf_static of a moving robot."""
    from typer.testing import CliRunner

    from pomona.cli.main import app

    out = tmp_path_factory.mktemp("follow") / "run.mcap"
    res = CliRunner().invoke(app, ["follow", "sim", "follow-yard", "--seed", "3", "--duration", "6", "--json",
                                   str(out.with_suffix(".json")), "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture
def node_log_dir(tmp_path) -> Path:
    """A folder for a child node's log."""
    d = tmp_path / "node"
    d.mkdir()
    return d
