"""A gallery from a recording's camera topics and a CSV of views (seed 001: four views per worker)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from pomona.cli.follow_gallery import gallery_app
from pomona.errors import InputError
from pomona.follow.rgbd.embed import HueSatEmbedder
from pomona.follow.rgbd.gallery import Gallery
from pomona.follow.rgbd.gallery_bag import build_gallery_from_recording
from pomona.io import to_ros
from pomona.io.writer import BagWriter
from pomona.types import Image
from tests.follow.rgbd.synthetic_rgbd import KHAKI, WHITE, frame, person, true_box

runner = CliRunner()


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Two frames (one per worker) as rgb8 colour and 16UC1 depth (mm), 20 ms apart, and their true boxes."""
    d = tmp_path_factory.mktemp("bag")
    bag_path = d / "views.mcap"
    scenes = [(person(3.0, 0.0, label=1), 1), (person(3.0, 0.2, label=2, shirt=WHITE, trousers=KHAKI), 2)]
    boxes, frames = [], []
    with BagWriter(bag_path) as bag:
        bag.add_topic("/camera/color/image_raw", "sensor_msgs/msg/Image")
        bag.add_topic("/camera/depth/image_raw", "sensor_msgs/msg/Image")
        for k, (solids, label) in enumerate(scenes):
            f, labels = frame(solids, stamp_ns=(k + 1) * 10 ** 9)
            mm = np.round(f.depth * 1000).astype(np.uint16)
            bag.write("/camera/color/image_raw", f.stamp_ns,
                      to_ros.image_msg(Image(f.stamp_ns, "camera_color_optical_frame", f.rgb, "rgb8")))
            bag.write("/camera/depth/image_raw", f.stamp_ns + 20_000_000,
                      to_ros.image_msg(Image(f.stamp_ns + 20_000_000, "camera_color_optical_frame", mm, "16UC1")))
            boxes.append(true_box(labels, label))
            frames.append((f, mm))
    return bag_path, boxes, frames


def views_csv(path, rows):
    path.write_text("person,stamp_ns,x,y,w,h\n" + "".join(f"{p},{t},{b.x},{b.y},{b.w},{b.h}\n" for p, t, b in rows))
    return path


def test_views_are_embedded_from_the_nearest_frames(recording, tmp_path):
    bag, boxes, frames = recording
    emb = HueSatEmbedder()
    views = views_csv(tmp_path / "v.csv", [("anna", 10 ** 9 + 5_000_000, boxes[0]), ("ben", 2 * 10 ** 9, boxes[1])])
    with pytest.warns(UserWarning):  # one view each, fewer than the seed's four
        g = build_gallery_from_recording(bag, views, emb, "/camera/color/image_raw", "/camera/depth/image_raw")
    assert g.view_counts() == {"anna": 1, "ben": 1}
    f, mm = frames[0]
    ref = emb.embed(f.rgb, mm.astype(np.float32) * 1e-3, boxes[0])  # the depth in metres, from millimetres
    np.testing.assert_allclose(g.views("anna")[0], ref, atol=1e-6)
    assert g.identify(ref).person == "anna"


def test_bad_views_and_topics_are_clear_errors(recording, tmp_path):
    bag, boxes, _ = recording
    emb = HueSatEmbedder()
    with pytest.raises(InputError, match="no colour frame within 50 ms"):
        build_gallery_from_recording(bag, views_csv(tmp_path / "a.csv", [("anna", 5 * 10 ** 9, boxes[0])]), emb,
                                     "/camera/color/image_raw")
    with pytest.raises(InputError, match="has no topic /cam"):
        build_gallery_from_recording(bag, views_csv(tmp_path / "b.csv", [("anna", 10 ** 9, boxes[0])]), emb, "/cam")
    (tmp_path / "c.csv").write_text("who,when\nanna,1\n")
    with pytest.raises(InputError, match="header must be person,stamp_ns,x,y,w,h"):
        build_gallery_from_recording(bag, tmp_path / "c.csv", emb, "/camera/color/image_raw")
    (tmp_path / "d.csv").write_text("person,stamp_ns,x,y,w,h\nanna,1,0,0,-5,10\n")
    with pytest.raises(InputError, match="row 2"):
        build_gallery_from_recording(bag, tmp_path / "d.csv", emb, "/camera/color/image_raw")


def test_cli_from_bag(recording, tmp_path):
    bag, boxes, _ = recording
    views = views_csv(tmp_path / "v.csv", [("anna", 10 ** 9, boxes[0]), ("anna", 2 * 10 ** 9, boxes[1])])
    out = tmp_path / "g.npz"
    res = runner.invoke(gallery_app, ["from-bag", str(bag), "--views", str(views), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "anna: 2 views" in res.output and Gallery.load(out).view_counts() == {"anna": 2}
    res = runner.invoke(gallery_app, ["from-bag", str(bag), "--views", str(tmp_path / "none.csv"), "--out",
                                      str(tmp_path / "x.npz")])
    assert res.exit_code == 2 and "views file not found" in res.output
