"""Build the RGB-D stages a :class:`~pomona.follow.rgbd.config.RgbdFollowConfig` names (tracker, detector,
embedder, keypoint check, ReID verifier); any part given explicitly is used as is."""

from __future__ import annotations

from dataclasses import dataclass

from pomona.errors import ConfigError
from pomona.follow.rgbd.config import RgbdFollowConfig


@dataclass
class Parts:
    """The stages of one follower (None where a part is not used)."""

    tracker: object | None
    detector: object | None
    embedder: object | None
    keypoints: object | None
    verifier: object | None


def gallery_arguments(cfg: RgbdFollowConfig, gallery, person, *, names: tuple[str, str] = ("--gallery", "--person"),
                      reid: str = "reid.enabled") -> dict:
    """The :class:`~pomona.follow.rgbd.follower.RgbdFollower` keywords for a gallery file and the worker's id in it
    (``{}`` without a gallery); :class:`ConfigError` naming the options ``names`` when they do not go together, and
    when the gallery's embedder is not the configured one."""
    from pomona.follow.rgbd.gallery import Gallery

    g_name, p_name = names
    if not gallery:
        if person:
            raise ConfigError(f"{p_name} names a worker of a {g_name}: give the gallery too")
        return {}
    if not cfg.reid.enabled:
        raise ConfigError(f"{g_name} needs re-identification on (it is off: {reid}=false)")
    if not person:
        raise ConfigError(f"{g_name} needs {p_name}: the gallery id of the worker to follow")
    g = Gallery.load(gallery)
    g.check_embedder(make_embedder(cfg))
    return {"gallery": g, "target_person": str(person)}


def make_embedder(cfg: RgbdFollowConfig):
    """The embedder ``cfg.embedder`` names."""
    from pomona.follow.rgbd.embed import HueSatEmbedder, OnnxEmbedder

    ec = cfg.embedder
    if ec.kind == "huesat":
        return HueSatEmbedder(ec.huesat)
    if ec.model is None:
        raise ConfigError("embedder.kind onnx needs embedder.model (the ONNX file)")
    return OnnxEmbedder(ec.model, ec.input_size, ec.mean, ec.std)


def make_keypoints(cfg: RgbdFollowConfig):
    """The keypoint check ``cfg.keypoints`` names (None: off)."""
    from pomona.follow.rgbd.keypoints import DepthKeypointCheck, OnnxKeypointCheck

    kc = cfg.keypoints
    if kc.kind == "off":
        return None
    if kc.kind == "depth":
        return DepthKeypointCheck(kc.depth)
    if kc.model is None:
        raise ConfigError("keypoints.kind onnx needs keypoints.model (the ONNX file)")
    return OnnxKeypointCheck(kc.model, kc.input_size, min_confidence=kc.min_confidence)


def build_parts(cfg: RgbdFollowConfig, *, camera=None, tracker=None, detector=None, embedder=None, keypoints=None,
                verifier=None, gallery=None, target_person: str | None = None) -> Parts:
    """The parts of a follower. ``tracker=False`` / ``detector=False``: not wanted (the fused follower)."""
    from pomona.follow.rgbd.detector import make_detector
    from pomona.follow.rgbd.reid import ReidVerifier
    from pomona.follow.rgbd.tracker import make_tracker

    if tracker is None:
        tracker = make_tracker(cfg.tracker)
    if detector is None:
        dc = cfg.detector
        if camera is None:
            detector = make_detector(dc)
        else:  # the depth detector's ground plane comes from the camera's mount
            k = camera.K
            mount = camera.config
            dc = dc.model_copy(update={"depth": dc.depth.model_copy(update={
                "camera_height": float(mount.xyz[2]), "camera_pitch_deg": float(mount.rpy_deg[1])})})
            detector = make_detector(dc, fx=k[0, 0], fy=k[1, 1], cx=k[0, 2], cy=k[1, 2])
    if embedder is None:
        embedder = make_embedder(cfg)
    if keypoints is None:
        keypoints = make_keypoints(cfg)
    if verifier is None and cfg.reid.enabled:
        verifier = ReidVerifier(cfg.reid, gallery, target_person, embedder)
    return Parts(tracker or None, detector or None, embedder, keypoints or None, verifier)
