"""A simulated run's ReID gallery: every walker photographed from four directions (seed 001 §2.2.3, §3.2.2).

Before work seed 001 collects "images of each participant from four different
angles" and stores their features. :func:`sim_gallery` does the same in the very
world a run will use (:class:`~pomona.sim.recorder.Simulation` of the same
scenario and seed, so drawn clothing matches): each walker alone 2.5 m in front of
the robot's camera, facing 0°, 90°, 180° and 270° (:class:`~pomona.sim.reid_scene.ReidStage`),
its visible box from the segmentation truth embedded. Person ids are the walker
ids as text.
"""

from __future__ import annotations

from pomona.errors import ConfigError
from pomona.follow.rgbd.gallery import Gallery
from pomona.sim.recorder import Simulation
from pomona.sim.reid_scene import GALLERY_ANGLES, ReidStage
from pomona.sim.scenario import Scenario


def sim_gallery(scn: Scenario, seed: int, embedder, distance: float = 2.5, angles=GALLERY_ANGLES) -> Gallery:
    """The gallery of ``scn``'s walkers as seed ``seed`` draws them (see the module docstring)."""
    if not scn.cameras:
        raise ConfigError(f"scenario {scn.name!r} has no camera to photograph the workers with")
    sim = Simulation(scn, seed)
    gallery = Gallery.for_embedder(embedder)
    stage = ReidStage(scn, seed, world=sim.world)
    try:
        for wid in stage.ids:
            for view in stage.gallery(wid, distance, angles):
                truth = view.truth(wid)
                if truth is None or truth.visible_box is None:
                    continue
                gallery.add(str(wid), embedder.embed(view.rgb, view.depth, truth.visible_box))
    finally:
        stage.close()
        sim.lidar.close()
    if len(gallery) == 0:
        raise ConfigError(f"no walker of {scn.name!r} could be photographed")
    return gallery
