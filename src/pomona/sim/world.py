"""Build the MuJoCo world of a scenario with ``mujoco.MjSpec`` and keep its ground-truth tables.

Static geometry (ground, trees, posts, clutter, walls) sits in the world body;
walkers, movers (:mod:`pomona.sim.movers`) and the robot are *mocap* bodies whose
poses the simulator sets at every beam chunk, so the same model serves ray
casting and rendering. For each geom the world keeps its class
(:mod:`pomona.sim.labels`), the id of the object it belongs to (walker id, tree
id, clutter id, mover id) and its reflectivity.

Rendering: walkers wear their :class:`~pomona.sim.walker.Clothing`; the light is a
directional sun and MuJoCo's headlight (diffuse and ambient), all scaled by
``scenario.lighting`` (:func:`~pomona.sim.scenario.lighting_scale`; medium = 1).
No light casts shadows, no material reflects and there is no skybox texture, so
the sky renders black with no depth (rendering speed, see ``CameraRenderer``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pomona.sim import labels
from pomona.sim.camera import add_camera
from pomona.sim.clutter import StaticPart, clutter_parts, wall_parts
from pomona.sim.movers import MoverModel, mover_models, pose_movers
from pomona.sim.obstacles import ObstacleTruth, mover_obstacles, static_obstacles, trunk_obstacles
from pomona.sim.orchard import TreeSpec, branch_segments, layout_trees, leaf_mesh, low_leaf_mesh, tube_mesh
from pomona.sim.scenario import Scenario, WalkerConfig, lighting_scale
from pomona.sim.terrain import Terrain
from pomona.sim.trellis import NETTING_ID, grass_mesh, netting_mesh, trellis_parts
from pomona.sim.walker import (HIDDEN_Z, Body, Clothing, WalkerScript, clothing_rng, limb_angles, resolve_bodies,
                                resolve_clothing, sample_body)

LIMBS = ("leg_l", "leg_r", "arm_l", "arm_r")


def quat_wxyz_yaw_pitch(yaw: np.ndarray, pitch: np.ndarray | float = 0.0) -> np.ndarray:
    """MuJoCo quaternions ``(w, x, y, z)`` of ``R_z(yaw) · R_y(pitch)`` (broadcasts)."""
    yaw = np.asarray(yaw, float)
    pitch = np.broadcast_to(np.asarray(pitch, float), yaw.shape)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    return np.stack((cy * cp, -sy * sp, cy * sp, sy * cp), axis=-1)


@dataclass
class WalkerModel:
    """A walker in the model: its script, body, clothing, id and the mocap ids of its five bodies."""

    id: int
    script: WalkerScript
    body: Body
    clothing: Clothing | None = None
    mocap_torso: int = -1
    mocap_limbs: dict[str, int] = field(default_factory=dict)
    torso_geom: int = -1


@dataclass
class World:
    """A compiled world: MuJoCo model and data plus the ground-truth tables of every geom."""

    scenario: Scenario
    model: object
    data: object
    terrain: Terrain
    row_ys: list[float]
    trees: list[TreeSpec]
    statics: list[StaticPart]
    walkers: list[WalkerModel]
    robot_body: int
    robot_mocap: int
    geom_label: np.ndarray
    geom_object: np.ndarray
    geom_reflectivity: np.ndarray
    movers: list[MoverModel] = field(default_factory=list)
    _static_obstacles: list[ObstacleTruth] | None = field(default=None, repr=False)

    def obstacles_at(self, t: float, trunks: bool = False) -> list[ObstacleTruth]:
        """Obstacle footprints at time ``t`` (s): every static part and the movers present then.

        Static parts are clutter, walls, trellis posts and wires (``moving`` False);
        movers are ``moving`` True. ``trunks`` adds the tree trunks (ids = tree ids,
        kind ``trunk``). For collision and clearance scoring (seed 001 §3.2.3: the
        robot must stop for an obstacle within 1 m ahead).
        """
        if self._static_obstacles is None:
            self._static_obstacles = static_obstacles(self.statics)
        out = list(self._static_obstacles)
        if trunks:
            out += trunk_obstacles(self.trees, self.terrain)
        return out + mover_obstacles(self.movers, float(t), self.terrain)

    def mocap_at(self, times: np.ndarray, robot_pos: np.ndarray, robot_quat_xyzw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poses of every mocap body at each of ``times`` (s): ``(T, nmocap, 3)`` positions, ``(T, nmocap, 4)`` wxyz quats.

        Vectorised over time for each walker; ``robot_pos``/``robot_quat_xyzw`` are ``(T, 3)``/``(T, 4)``.
        """
        times = np.atleast_1d(np.asarray(times, float))
        n_t = times.size
        pos = np.repeat(self.data.mocap_pos[None].copy(), n_t, axis=0)
        quat = np.repeat(self.data.mocap_quat[None].copy(), n_t, axis=0)
        for w in self.walkers:
            present = w.script.present(times)
            xy = w.script.position(times)
            yaw = w.script.heading(times)
            z0 = self.terrain.height(xy[:, 0], xy[:, 1])
            pos[:, w.mocap_torso] = np.column_stack((xy, z0))
            quat[:, w.mocap_torso] = quat_wxyz_yaw_pitch(yaw)
            angles = limb_angles(*w.script.gait(times))
            b = w.body
            c, s = np.cos(yaw), np.sin(yaw)
            for limb, mid in w.mocap_limbs.items():
                side = 1.0 if limb.endswith("_l") else -1.0
                if limb.startswith("leg"):
                    lat, z = side * (b.pelvis_half_width - b.leg_radius), b.hip_z
                else:
                    lat, z = side * (b.torso_half_width + b.arm_radius + 0.01), b.shoulder_z
                pos[:, mid] = np.column_stack((xy[:, 0] - s * lat, xy[:, 1] + c * lat, z0 + z))
                # a positive swing brings the limb forward: rotate by -angle about the lateral (y) axis
                quat[:, mid] = quat_wxyz_yaw_pitch(yaw, -angles[limb])
            ids = [w.mocap_torso, *w.mocap_limbs.values()]
            hidden = ~present
            if hidden.any():
                pos[np.ix_(np.flatnonzero(hidden), ids)] = (0.0, 0.0, HIDDEN_Z)
        pose_movers(self.movers, times, self.terrain, pos, quat, quat_wxyz_yaw_pitch)
        pos[:, self.robot_mocap] = robot_pos
        rq = np.asarray(robot_quat_xyzw, float).reshape(-1, 4)
        quat[:, self.robot_mocap] = rq[:, [3, 0, 1, 2]]
        return pos, quat

    def apply_mocap(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Set every mocap body's pose and update the geoms (kinematics only, no dynamics)."""
        import mujoco

        self.data.mocap_pos[:] = pos
        self.data.mocap_quat[:] = quat
        mujoco.mj_kinematics(self.model, self.data)
        if self.model.ncam or self.model.nlight:
            mujoco.mj_camlight(self.model, self.data)  # camera and light poses (not done by mj_kinematics)

    def pose_at(self, t: float, robot_pos: np.ndarray, robot_quat_xyzw: np.ndarray) -> None:
        """Pose walkers and robot at time ``t`` and update the geoms."""
        pos, quat = self.mocap_at(np.array([t]), np.asarray(robot_pos)[None], np.asarray(robot_quat_xyzw)[None])
        self.apply_mocap(pos[0], quat[0])


def add_lights(spec, scale: float = 1.0) -> None:
    """A sun (directional, no shadow) and the headlight, their diffuse and ambient parts times ``scale``.

    ``scale`` 1 is the default look (sun 0.7, headlight ambient 0.35, diffuse 0.4);
    seed 001 Table 3's low / medium / high illumination are the scales of
    :data:`pomona.sim.scenario.LIGHTING_LEVELS`. Bright surfaces saturate under
    high light, where a RealSense loses depth (seed 001 Fig. 6,
    :mod:`pomona.sim.depth_noise`).
    """
    import mujoco

    sun = spec.worldbody.add_light()
    sun.name = "sun"
    sun.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    sun.dir = [0.3, 0.2, -1.0]
    sun.diffuse = [0.7 * scale] * 3
    sun.castshadow = False
    spec.visual.headlight.ambient = [0.35 * scale] * 3
    spec.visual.headlight.diffuse = [0.4 * scale] * 3


def build_walker_configs(scn: Scenario, rng: np.random.Generator) -> list[WalkerConfig]:
    """The scripted walkers plus ``crowd.count`` random ones, each with a unique id."""
    cfgs = [w.model_copy() for w in scn.walkers]
    crowd = scn.crowd
    x0, y0, x1, y1 = crowd.region
    for _ in range(crowd.count):
        pts = [(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))) for _ in range(crowd.waypoints)]
        pauses = {i: float(rng.uniform(*crowd.pause)) for i in range(1, crowd.waypoints) if rng.uniform() < 0.5}
        cfgs.append(WalkerConfig(path=pts, speed=float(rng.uniform(*crowd.speed)), pauses=pauses,
                                 start_time=float(rng.uniform(0, scn.duration / 2))))
    used = {w.id for w in cfgs if w.id is not None}
    next_id = 0
    out = []
    for w in cfgs:
        if w.id is None:
            while next_id in used:
                next_id += 1
            w = w.model_copy(update={"id": next_id})
            used.add(next_id)
        out.append(w)
    return out


def _extents(scn: Scenario, trees: list[TreeSpec], walkers: list[WalkerConfig]) -> tuple[float, float, float, float]:
    pts = [(t.x, t.y) for t in trees]
    pts += [p for w in walkers for p in w.path]
    pts += list(scn.robot.path) + [scn.robot.start[:2]]
    pts += [(c.x, c.y) for c in scn.clutter]
    pts += [p for m in scn.movers for p in m.path]
    if scn.room is not None:
        pts += [(scn.room.x_min, scn.room.y_min), (scn.room.x_max, scn.room.y_max)]
    arr = np.asarray(pts, float)
    m = scn.terrain.margin
    return arr[:, 0].min() - m, arr[:, 0].max() + m, arr[:, 1].min() - m, arr[:, 1].max() + m


def build_world(scn: Scenario, rng: np.random.Generator) -> World:
    """Compile the scenario's world. The same ``rng`` state gives the same world."""
    import mujoco

    row_ys, trees = layout_trees(scn.orchard, rng)
    walker_cfgs = build_walker_configs(scn, rng)
    terrain = Terrain(scn.terrain, row_ys, rng)
    spec = mujoco.MjSpec()
    spec.modelname = scn.name
    meta: list[tuple[int, int, float]] = []  # per geom, in creation order: label, object, reflectivity

    def add(parent, label: int, obj: int, refl: float, **kw):
        g = parent.add_geom()
        g.contype = 0
        g.conaffinity = 0
        for k, v in kw.items():
            setattr(g, k, v)
        meta.append((label, obj, refl))
        return g

    def add_mesh(name: str, verts: np.ndarray, faces: np.ndarray, label: int, obj: int, refl: float, rgba: list[float]):
        """A static triangle-mesh geom (a BVH per mesh keeps rays cheap)."""
        mesh = spec.add_mesh()
        mesh.name = name
        mesh.uservert = np.asarray(verts, float).ravel().tolist()
        mesh.userface = np.asarray(faces, np.int64).ravel().tolist()
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        return add(spec.worldbody, label, obj, refl, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, rgba=rgba)

    # ---- ground
    x0, x1, y0, y1 = _extents(scn, trees, walker_cfgs)
    if terrain.flat:
        add(spec.worldbody, labels.GROUND, -1, 0.2, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], rgba=[0.45, 0.4, 0.3, 1])
    else:
        xs, ys, z = terrain.grid(x0, x1, y0, y1)
        gx, gy = np.meshgrid(xs, ys)
        verts = np.column_stack((gx.ravel(), gy.ravel(), z.ravel()))
        idx = np.arange(verts.shape[0]).reshape(len(ys), len(xs))
        a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
        faces = np.concatenate((np.column_stack((a, b, c)), np.column_stack((a, c, d))))
        add_mesh("terrain", verts, faces, labels.GROUND, -1, 0.2, [0.45, 0.4, 0.3, 1])

    # ---- trees: trunk cylinder, and one mesh per crown holding its leaves and scaffold branches
    for tree in trees:
        gz = float(terrain.height(tree.x, tree.y))
        # the trunk runs from 10 cm below the ground, along its lean, a quarter of the crown into the crown
        length = tree.trunk_height + 0.25 * tree.crown_height
        base = np.array([tree.x, tree.y, gz]) - 0.1 * tree.axis()
        top = np.array([tree.x, tree.y, gz]) + length / np.cos(tree.lean) * tree.axis()
        add(spec.worldbody, labels.TRUNK, tree.id, 0.3, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[tree.trunk_radius, 0, 0], fromto=np.concatenate((base, top)).tolist(), rgba=[0.4, 0.25, 0.1, 1])
        verts, faces = leaf_mesh(tree, gz, scn.orchard, rng)
        bverts, bfaces = tube_mesh(branch_segments(tree, gz, scn.orchard.branches_per_tree, rng))
        verts, faces = np.vstack((verts, bverts)), np.vstack((faces, bfaces + len(verts)))
        lverts, lfaces = low_leaf_mesh(tree, gz, scn.orchard, rng)  # pre-harvest foliage beside the trunk
        verts, faces = np.vstack((verts, lverts)), np.vstack((faces, lfaces + len(verts)))
        if len(faces):
            add_mesh(f"crown_{tree.id}", verts, faces, labels.FOLIAGE, tree.id, 0.4, [0.15, 0.5, 0.15, 1])

    # ---- grass: one mesh of blades over the orchard (label foliage)
    gverts, gfaces = grass_mesh(scn.orchard, row_ys, terrain, rng)
    if len(gfaces):
        add_mesh("grass", gverts, gfaces, labels.FOLIAGE, -1, 0.35, [0.3, 0.6, 0.2, 1])

    # ---- top hail netting: one mesh of strands over the block (label post: trellis structure)
    nverts, nfaces = netting_mesh(scn.orchard, row_ys, terrain)
    if len(nfaces):
        add_mesh("netting", nverts, nfaces, labels.POST, NETTING_ID, 0.5, [0.85, 0.85, 0.85, 1])

    # ---- posts, clutter and walls
    statics: list[StaticPart] = []
    statics += trellis_parts(scn.orchard, trees, row_ys, terrain)
    for i, item in enumerate(scn.clutter):
        statics += clutter_parts(item, 2000 + i, float(terrain.height(item.x, item.y)))
    if scn.room is not None:
        statics += wall_parts(scn.room, 3000)
    for part in statics:
        if part.fromto is not None:
            add(spec.worldbody, part.label, part.object_id, part.reflectivity, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[part.half[0], 0, 0], fromto=list(part.fromto), rgba=[0.55, 0.55, 0.5, 1])
            continue
        gtype = mujoco.mjtGeom.mjGEOM_BOX if part.shape == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
        size = list(part.half) if part.shape == "box" else [part.half[0], part.half[2], 0]
        add(spec.worldbody, part.label, part.object_id, part.reflectivity, type=gtype, size=size, pos=list(part.centre),
            quat=quat_wxyz_yaw_pitch(np.array(part.yaw)).tolist(), rgba=[0.6, 0.6, 0.65, 1])

    # ---- walkers: torso body (pelvis, torso, head) and four limb bodies, all mocap
    walkers: list[WalkerModel] = []
    walker_geoms: list[tuple[WalkerModel, int]] = []
    # every walker draws a body, in order (a look-alike's draw is then replaced), so
    # making a walker a look-alike (body_like) changes no other walker's body
    bodies = resolve_bodies(walker_cfgs, [sample_body(rng, wc.reflectivity) for wc in walker_cfgs])
    # clothing: one stream per walker beside the world's (no draw from rng), so bodies and lidar are unchanged
    clothes = resolve_clothing(walker_cfgs, [clothing_rng(rng, i) for i in range(len(walker_cfgs))])
    for wc, body, clothing in zip(walker_cfgs, bodies, clothes):
        wm = WalkerModel(id=int(wc.id), script=WalkerScript(wc), body=body, clothing=clothing)
        shirt, trousers, skin = ([*clothing.shirt, 1.0], [*clothing.trousers, 1.0], [*clothing.skin, 1.0])
        tb = spec.worldbody.add_body()
        tb.name = f"walker_{wm.id}"
        tb.mocap = True
        tb.pos = [0, 0, HIDDEN_Z]
        pz, ph = body.pelvis_z
        add(tb, labels.PERSON, wm.id, body.reflectivity, type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            size=[body.torso_half_depth * 0.95, body.pelvis_half_width, ph], pos=[0, 0, pz], rgba=trousers)
        tz, th = body.torso_z
        add(tb, labels.PERSON, wm.id, body.reflectivity, type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            size=[body.torso_half_depth, body.torso_half_width, th], pos=[0, 0, tz], rgba=shirt)
        walker_geoms.append((wm, len(meta) - 1))
        add(tb, labels.PERSON, wm.id, 0.3, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1 * body.s, 0, 0],
            pos=[0, 0, body.height - 0.11 * body.s], rgba=skin)
        for limb in LIMBS:
            lb = spec.worldbody.add_body()
            lb.name = f"walker_{wm.id}_{limb}"
            lb.mocap = True
            lb.pos = [0, 0, HIDDEN_Z]
            if limb.startswith("leg"):
                radius, length = body.leg_radius, body.hip_z - body.leg_radius
            else:
                radius, length = body.arm_radius, 0.62 * body.s
            add(lb, labels.PERSON, wm.id, body.reflectivity, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                size=[radius, 0, 0], fromto=[0, 0, 0, 0, 0, -length], rgba=trousers if limb.startswith("leg") else shirt)
        walkers.append(wm)

    # ---- movers: one mocap body each holding a box or cylinder (label clutter, ids MOVER_ID_BASE…)
    movers = mover_models(scn.movers)
    for mv in movers:
        mb = spec.worldbody.add_body()
        mb.name = f"mover_{mv.id}"
        mb.mocap = True
        mb.pos = [0, 0, HIDDEN_Z]
        hx, hy, hz = mv.half
        if mv.shape == "box":
            gtype, size = mujoco.mjtGeom.mjGEOM_BOX, [hx, hy, hz]
        else:
            gtype, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [hx, hz, 0]
        add(mb, labels.CLUTTER, mv.id, mv.reflectivity, type=gtype, size=size, pos=[0, 0, mv.bottom + hz],
            rgba=[0.75, 0.55, 0.3, 1])

    # ---- the robot: a chassis box, excluded from its own lidar
    rb = spec.worldbody.add_body()
    rb.name = "robot"
    rb.mocap = True
    sx, sy, sz = scn.robot.size
    add(rb, labels.ROBOT, -1, 0.3, type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx / 2, sy / 2, sz / 2], pos=[0, 0, sz / 2 + 0.1],
        rgba=[0.8, 0.5, 0.1, 1])
    mast = scn.lidar.xyz[2] - 0.05
    add(rb, labels.ROBOT, -1, 0.3, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, mast / 2, 0],
        pos=[scn.lidar.xyz[0], scn.lidar.xyz[1], mast / 2], rgba=[0.3, 0.3, 0.3, 1])

    for cam in scn.cameras:
        add_camera(rb, cam)
    add_lights(spec, lighting_scale(scn.lighting))

    model = spec.compile()
    data = mujoco.MjData(model)
    if model.ngeom != len(meta):
        raise RuntimeError(f"geom bookkeeping mismatch: {model.ngeom} geoms, {len(meta)} records")
    arr = np.asarray(meta, dtype=float)
    for wm in walkers:
        wm.mocap_torso = int(model.body_mocapid[model.body(f"walker_{wm.id}").id])
        wm.mocap_limbs = {limb: int(model.body_mocapid[model.body(f"walker_{wm.id}_{limb}").id]) for limb in LIMBS}
    for wm, gid in walker_geoms:
        wm.torso_geom = gid
    for mv in movers:
        mv.mocap = int(model.body_mocapid[model.body(f"mover_{mv.id}").id])
    robot_body = model.body("robot").id
    world = World(
        scenario=scn, model=model, data=data, terrain=terrain, row_ys=row_ys, trees=trees, statics=statics,
        walkers=walkers, robot_body=robot_body, robot_mocap=int(model.body_mocapid[robot_body]),
        geom_label=arr[:, 0].astype(np.uint8), geom_object=arr[:, 1].astype(np.int32), geom_reflectivity=arr[:, 2],
        movers=movers,
    )
    return world
