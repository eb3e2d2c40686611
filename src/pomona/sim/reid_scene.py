"""Static re-identification scenes: seed 001 §3.2.3's Table 3 protocol, simulated.

Seed 001 §3.2.3 tests ReID "in static scenarios with varying numbers of
personnel and environmental conditions": 3, 5 or 7 people on the orchard main
road (medium illumination), between tree rows (low) and on a lawn (high)
(Table 3), after collecting "images of each participant from four different
angles" as the gallery. Here:

- :func:`reid_scenario` builds the scene in code: a flat yard (``background``
  ``yard``) or two rows of bare trunks (``rows``), a static robot with a front
  camera (:func:`reid_camera`), ``n`` walkers standing still 2–5 m ahead,
  spread over the field of view (:func:`spread_positions`), with the given or
  drawn clothing, facing random directions;
- :class:`ReidStage` renders it: :meth:`ReidStage.gallery` shows each person
  alone at 2.5 m facing 0°, 90°, 180° and 270° from the camera (0°: facing it),
  :meth:`ReidStage.scene` everyone at their places; each view holds the colour
  and depth images and the truth (:class:`pomona.sim.camera_truth.PersonInView`:
  id, visible box, full box) per person.

:data:`TABLE3` maps the seed's three environments to a background and lighting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pomona.sim.camera import CameraConfig, CameraRenderer, intrinsics
from pomona.sim.camera_truth import CameraTruth, PersonInView
from pomona.sim.scenario import Scenario, WalkerConfig
from pomona.sim.walker import WalkerScript

#: Seed 001 Table 3 environments → (background, lighting).
TABLE3 = {"main_road": ("yard", "medium"), "between_rows": ("rows", "low"), "lawn": ("yard", "high")}
#: Gallery views (deg): the person's facing relative to looking at the camera (seed 001 §3.2.3: four angles).
GALLERY_ANGLES = (0.0, 90.0, 180.0, 270.0)


def reid_camera(width: int = 640, height: int = 480) -> CameraConfig:
    """The front camera of the RGB-D scenarios: 58° vertical field of view, 1.0 m up at the robot's front."""
    return CameraConfig(name="camera", width=width, height=height, fovy_deg=58.0, rate_hz=15.0, xyz=(0.62, 0.0, 1.0))


def spread_positions(n: int, rng: np.random.Generator, camera: CameraConfig, near: float = 2.0, far: float = 5.0,
                     tries: int = 2000) -> list[tuple[float, float]]:
    """``n`` standing places (x, y in base_link, m) ``near``–``far`` ahead of the camera, mostly unoccluded.

    Places are drawn uniformly in the field of view (margin 0.35 m each side);
    one is kept when its angular interval (±0.25 m / range, a shoulder's half
    width) overlaps no kept one by more than half — so most people are visible,
    and some are partly hidden, as in a group. After ``tries`` draws the rest
    are accepted without the check.
    """
    K = intrinsics(camera)
    tan_h = (camera.width / 2) / K[0, 0]
    cx = camera.xyz[0]
    kept: list[tuple[float, float]] = []
    n_try = 0
    while len(kept) < n:
        r = float(rng.uniform(near, far))
        half = max(r * tan_h - 0.35, 0.0)
        y = float(rng.uniform(-half, half)) + camera.xyz[1]
        n_try += 1
        ok = True
        if n_try < tries:
            b, w = np.arctan2(y - camera.xyz[1], r), 0.25 / r
            for kx, ky in kept:
                kr = kx - cx
                kb, kw = np.arctan2(ky - camera.xyz[1], kr), 0.25 / kr
                overlap = min(b + w, kb + kw) - max(b - w, kb - kw)
                if overlap > 0.5 * min(2 * w, 2 * kw):
                    ok = False
                    break
        if ok:
            kept.append((cx + r, y))
    return kept


def reid_scenario(n: int, *, lighting: str | float = "medium", background: str = "yard", seed: int = 0,
                  walkers: list[dict] | None = None, camera: CameraConfig | None = None) -> Scenario:
    """A static scene of ``n`` people (seed 001 Table 3: 3, 5 or 7) in front of a static robot's camera.

    ``walkers[i]`` (optional) holds :class:`~pomona.sim.scenario.WalkerConfig`
    fields for person ``i`` (``shirt``, ``trousers``, ``clothes_like``,
    ``body_like``, ``path`` with one point, ``yaw_deg``); places and facings not
    given are drawn from ``seed`` (:func:`spread_positions`, uniform yaw).
    ``background``: ``yard`` (flat, empty) or ``rows`` (two rows of bare trunks
    at y = ±2.5 m).
    """
    from pomona.errors import ConfigError

    if n < 1:
        raise ConfigError(f"a ReID scene needs at least one person, got {n}")
    if background not in ("yard", "rows"):
        raise ConfigError(f"background must be yard or rows, not {background!r}")
    extra = list(walkers or [])
    if len(extra) > n:
        raise ConfigError(f"{len(extra)} walker settings for {n} people")
    camera = camera or reid_camera()
    rng = np.random.default_rng([int(seed), 0x5E1D])
    places = spread_positions(n, rng, camera)
    yaws = rng.uniform(0.0, 360.0, n)
    people = []
    for i in range(n):
        w = {"id": i, "path": [list(places[i])], "speed": 0.0, "yaw_deg": float(yaws[i])}
        w.update(extra[i] if i < len(extra) else {})
        people.append(w)
    orchard = {"kind": "none"}
    if background == "rows":
        orchard = {"kind": "citrus", "rows": 2, "first_row_y": -2.5, "row_spacing": [5.0, 5.0],
                   "plant_spacing": [2.5, 3.0], "start_x": -1.0, "row_length": 12.0, "trunk_height": [1.3, 1.5],
                   "trunk_radius": [0.06, 0.10], "crown_height": [0.4, 0.6], "crown_radius": [0.3, 0.4],
                   "leaves_per_m3": 0, "branches_per_tree": 0}
    return Scenario.model_validate({
        "name": f"reid-{n}-{background}", "duration": 1.0, "orchard": orchard, "terrain": {"margin": 3.0},
        "walkers": people, "robot": {"mode": "static"}, "cameras": [camera.model_dump()], "lighting": lighting,
    })


@dataclass(frozen=True)
class ReidView:
    """One rendered view: colour, depth and the truth of every person in it; ``angle_deg`` for gallery views."""

    rgb: np.ndarray
    depth: np.ndarray
    people: list[PersonInView]
    person_id: int | None = None
    angle_deg: float | None = None

    def truth(self, person_id: int) -> PersonInView | None:
        """The truth of one person (None: not in the image)."""
        return next((p for p in self.people if p.id == person_id), None)


def crop(image: np.ndarray, box) -> np.ndarray:
    """The pixels of ``image`` inside ``box`` (a :class:`pomona.follow.rgbd.box.Box`, OpenCV convention)."""
    x, y, w, h = box.as_int()
    return image[max(y, 0):y + h, max(x, 0):x + w]


class ReidStage:
    """A compiled ReID scene with its renderers; :meth:`close` (or ``with``) when done."""

    def __init__(self, scn: Scenario, seed: int = 0, world=None) -> None:
        """``world``: an already built world of ``scn`` (e.g. a :class:`~pomona.sim.recorder.Simulation`'s, so the
        gallery shows the very clothing drawn for that run); otherwise one is built from ``seed``."""
        from pomona.sim.world import build_world

        if not scn.cameras:
            from pomona.errors import ConfigError

            raise ConfigError(f"scenario {scn.name} has no camera")
        self.scn = scn
        self.camera = scn.cameras[0]
        self.world = world if world is not None else build_world(scn, np.random.default_rng(seed))
        self._scripts = {w.id: w.script for w in self.world.walkers}
        self.renderer = CameraRenderer(self.world, self.camera, seed=seed)
        self.truth = CameraTruth(self.world, self.camera)

    @property
    def ids(self) -> list[int]:
        """The people's walker ids."""
        return [w.id for w in self.world.walkers]

    def _pose(self, scripts: dict[int, WalkerScript]) -> None:
        for w in self.world.walkers:
            w.script = scripts[w.id]
        x, y, yaw = self.scn.robot.start
        q = np.array([0.0, 0.0, np.sin(np.radians(yaw) / 2), np.cos(np.radians(yaw) / 2)])
        self.world.pose_at(0.0, np.array([x, y, 0.0]), q)

    def _view(self, **kw) -> ReidView:
        rgb, depth = self.renderer.render()
        return ReidView(rgb=rgb, depth=depth, people=self.truth.people(), **kw)

    def scene(self) -> ReidView:
        """Everyone at their places (seed 001 Table 3's test scene)."""
        self._pose(self._scripts)
        return self._view()

    def gallery(self, person_id: int, distance: float = 2.5, angles=GALLERY_ANGLES) -> list[ReidView]:
        """Person ``person_id`` alone, ``distance`` m in front of the camera, facing each of ``angles`` (deg).

        Angle 0 faces the camera, 90 shows the person's left side, 180 the back
        (seed 001 §3.2.3: four views per participant in the database).
        """
        from pomona.errors import ConfigError

        if person_id not in self._scripts:
            raise ConfigError(f"no person {person_id} in {self.scn.name} (ids {self.ids})")
        hidden = WalkerScript(WalkerConfig(path=[(0.0, 0.0)], appear=False, start_time=1.0))
        x = self.camera.xyz[0] + distance
        views = []
        try:
            for a in angles:
                scripts = {i: hidden for i in self._scripts}
                facing = 180.0 + float(a)  # robot at the origin looking along +x: 180° faces it
                scripts[person_id] = WalkerScript(WalkerConfig(path=[(x, self.camera.xyz[1])], speed=0.0,
                                                               yaw_deg=facing))
                self._pose(scripts)
                views.append(self._view(person_id=person_id, angle_deg=float(a)))
        finally:
            for w in self.world.walkers:
                w.script = self._scripts[w.id]
        return views

    def close(self) -> None:
        """Free the renderers."""
        self.renderer.close()
        self.truth.close()

    def __enter__(self) -> ReidStage:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
