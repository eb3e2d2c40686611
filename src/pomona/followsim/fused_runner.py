"""Closed-loop lidar + camera following in the simulator (issue 9: fusion beats either sensor alone on WT).

The lidar runner (:func:`pomona.followsim.runner.run_follow`) with a
:class:`~pomona.follow.rgbd.fused.FusedFollower`: the lidar tracks and ranges the
people, and before each scan every camera frame due (the scenario's camera at its
rate, rendered at the robot's true pose with depth noise) is handed to the
follower, whose re-identification and pseudo-laser obstacles use it. The run is
scored like the lidar runs (laser frame, lidar visibility), so the three
sensor set-ups of ``pomona follow sim --sensor lidar|rgbd|fused`` report the same
JSON keys.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pomona.follow.config import FollowConfig
from pomona.follow.rgbd.config import RgbdFollowConfig
from pomona.follow.rgbd.frame import RgbdFrame
from pomona.follow.rgbd.fused import FusedFollower
from pomona.followsim.rgbd_runner import scenario_camera, sim_camera_model
from pomona.followsim.runner import FollowRun, run_follow
from pomona.sim.camera import CameraRenderer
from pomona.sim.scenario import Scenario


def run_follow_fused(scn: Scenario, seed: int, *, duration: float | None = None, model="torso",
                     config: FollowConfig | None = None, rgbd_config: RgbdFollowConfig | None = None,
                     target_walker: int = 0, camera: str | None = None, follower_kwargs: dict | None = None,
                     progress: Callable[[int, int], None] | None = None, **kwargs) -> FollowRun:
    """Run ``scn`` closed loop with a :class:`FusedFollower` (lidar + the scenario's camera); see the module docstring."""
    cam = scenario_camera(scn, camera)
    cfg = config or FollowConfig()
    ns0 = int(scn.start_time_s) * 1_000_000_000

    def factory(sim):
        lx, ly = float(scn.lidar.xyz[0]), float(scn.lidar.xyz[1])
        follower = FusedFollower(model, sim_camera_model(cam), cfg, rgbd_config,
                                 laser_in_base=(lx, ly, float(np.radians(scn.lidar.rpy_deg[2]))),
                                 **(follower_kwargs or {}))
        renderer = CameraRenderer(sim.world, cam, seed=sim.seed)
        period = 1.0 / cam.rate_hz
        state = {"next": 0}

        def before_scan(t: float) -> None:
            while state["next"] * period <= t + 1e-9:
                tf = state["next"] * period
                sim.pose_world(tf)
                rgb, depth = renderer.render()
                follower.on_frame(RgbdFrame(ns0 + int(round(tf * 1e9)), rgb, depth))
                state["next"] += 1

        return follower, before_scan, renderer.close

    return run_follow(scn, seed, duration=duration, model=model, config=cfg, target_walker=target_walker,
                      progress=progress, follower_factory=factory, **kwargs)
