"""``pomona follow gallery build | show``: the workers' ReID gallery (seed 001 §2.2.3, §3.2.2).

Before work, seed 001 photographs every worker from four directions and stores
the encoded features in a database. ``build`` does that from a folder of photos
(``DIR/<person_id>/*.png|jpg``, optional ``<name>.box.json`` and aligned
``<name>.depth.npy|.depth.png``); ``show`` prints what a gallery holds and how
separable its workers are.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import _stderr, clean_errors

gallery_app = typer.Typer(help="The workers' ReID gallery (seed 001): build it from photos or a simulated scenario, show it.",
                          no_args_is_help=True)


def _embedder(kind: str, model: Optional[Path], input_size: tuple[int, int], mean: tuple[float, float, float],
              std: tuple[float, float, float], overrides: Optional[list[str]]):
    """The embedder the options name."""
    from pomona.errors import ConfigError

    if kind == "huesat":
        if model is not None:
            raise ConfigError("--model is for --embedder onnx")
        from pomona.config import load_config
        from pomona.follow.rgbd.embed import HueSatConfig, HueSatEmbedder

        return HueSatEmbedder(load_config(HueSatConfig, None, overrides or []))
    if kind == "onnx":
        if model is None:
            raise ConfigError("--embedder onnx needs --model PATH (an ONNX ReID network)")
        if overrides:
            raise ConfigError("--set configures the huesat embedder only")
        from pomona.follow.rgbd.embed import OnnxEmbedder

        return OnnxEmbedder(model, input_size, mean, std)
    raise ConfigError(f"--embedder {kind!r}: choose huesat or onnx")


@gallery_app.command()
@clean_errors
def build(
    directory: Annotated[Path, typer.Argument(help="DIR/<person_id>/*.png|jpg: each image one view of that worker.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The gallery file to write (.npz).")],
    embedder: Annotated[str, typer.Option("--embedder", "-e", help="huesat (colour stripes, no weights) or onnx.")] = "huesat",
    model: Annotated[Optional[Path], typer.Option("--model", help="ONNX ReID network (with --embedder onnx).")] = None,
    input_size: Annotated[tuple[int, int], typer.Option("--input-size", help="The network's input W H (pixels).")] = (128, 256),
    mean: Annotated[tuple[float, float, float], typer.Option("--mean", help="Per-channel mean of x/255 (RGB).")] = (0.485, 0.456, 0.406),
    std: Annotated[tuple[float, float, float], typer.Option("--std", help="Per-channel std of x/255 (RGB).")] = (0.229, 0.224, 0.225),
    min_views: Annotated[int, typer.Option("--min-views", min=1, help="Warn for a worker with fewer views (seed 001: 4).")] = 4,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Override a HueSatConfig value, e.g. --set stripes=8.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
) -> None:
    """Embed every worker's photos and write the gallery; print persons × views."""
    from pomona.errors import InputError
    from pomona.follow.rgbd.gallery import build_gallery_from_dir

    if out.exists() and not overwrite:
        raise InputError("exists (use --overwrite to replace it)", path=out)
    emb = _embedder(embedder, model, input_size, mean, std, overrides)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gallery = build_gallery_from_dir(directory, emb, min_views=min_views)
    for w in caught:
        _stderr().print(f"warning: {w.message}", highlight=False, markup=False, soft_wrap=True)
    gallery.save(out)
    counts = gallery.view_counts()
    width = max(len(p) for p in counts)
    for p, n in counts.items():
        typer.echo(f"  {p:<{width}}  {n} view{'s' if n != 1 else ''}")
    typer.echo(f"wrote {out}: {len(counts)} persons, {sum(counts.values())} views, {gallery.dim}-D {emb.describe()['name']}")


@gallery_app.command("from-bag")
@clean_errors
def from_bag(
    recording: Annotated[Path, typer.Argument(help="A recording with the camera's colour (and aligned depth) images.")],
    views: Annotated[Path, typer.Option("--views", help="CSV person,stamp_ns,x,y,w,h: one row per view of a worker.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The gallery file to write (.npz).")],
    color_topic: Annotated[str, typer.Option("--color-topic")] = "/camera/color/image_raw",
    depth_topic: Annotated[Optional[str], typer.Option("--depth-topic", help="Aligned depth (32FC1 m or 16UC1 mm); "
                                                       "'' for none.")] = "/camera/depth/image_raw",
    min_views: Annotated[int, typer.Option("--min-views", min=1, help="Warn for a worker with fewer views (seed 001: 4).")] = 4,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Override a HueSatConfig value.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
) -> None:
    """Embed the workers' views listed in a CSV from a recording's camera topics and write the gallery."""
    from pomona.errors import InputError
    from pomona.follow.rgbd.gallery_bag import build_gallery_from_recording

    if out.exists() and not overwrite:
        raise InputError("exists (use --overwrite to replace it)", path=out)
    emb = _embedder("huesat", None, (128, 256), (0.485, 0.456, 0.406), (0.229, 0.224, 0.225), overrides)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gallery = build_gallery_from_recording(recording, views, emb, color_topic, depth_topic or None,
                                               min_views=min_views)
    for w in caught:
        _stderr().print(f"warning: {w.message}", highlight=False, markup=False, soft_wrap=True)
    gallery.save(out)
    counts = gallery.view_counts()
    typer.echo(f"wrote {out}: {len(counts)} persons ({', '.join(f'{p}: {n} views' for p, n in counts.items())}), "
               f"{gallery.dim}-D huesat")


@gallery_app.command("sim")
@clean_errors
def sim_cmd(
    scenario: Annotated[str, typer.Argument(help="A scenario with a camera, e.g. follow-rgbd-similar.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The gallery file to write (.npz).")],
    seed: Annotated[int, typer.Option("--seed", help="The run's seed (drawn clothing depends on it).")] = 0,
    distance: Annotated[float, typer.Option("--distance", help="Each worker stands this far in front of the camera (m).")] = 2.5,
    scenario_set: Annotated[Optional[list[str]], typer.Option("--scenario-set", help="Override a scenario value.")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Override a HueSatConfig value.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
) -> None:
    """Photograph every walker of a simulated scenario from four directions (seed 001) and write the gallery."""
    from pomona.errors import InputError
    from pomona.followsim.gallery import sim_gallery
    from pomona.sim.scenario import load_scenario

    if out.exists() and not overwrite:
        raise InputError("exists (use --overwrite to replace it)", path=out)
    scn = load_scenario(scenario, list(scenario_set or []))
    emb = _embedder("huesat", None, (128, 256), (0.485, 0.456, 0.406), (0.229, 0.224, 0.225), overrides)
    gallery = sim_gallery(scn, seed, emb, distance)
    gallery.save(out)
    counts = gallery.view_counts()
    typer.echo(f"wrote {out}: {len(counts)} persons ({', '.join(f'{p}: {n} views' for p, n in counts.items())}), "
               f"{gallery.dim}-D huesat")


@gallery_app.command()
@clean_errors
def show(
    gallery_path: Annotated[Path, typer.Argument(metavar="GALLERY", help="A gallery .npz written by `build`.")],
) -> None:
    """Print the persons, their views, the embedder and the person-to-person similarity matrix."""
    import json

    import numpy as np

    from pomona.follow.rgbd.gallery import Gallery

    gallery = Gallery.load(gallery_path)
    counts = gallery.view_counts()
    typer.echo(f"{gallery_path}: {len(counts)} persons, {sum(counts.values())} views, {gallery.dim}-D")
    typer.echo(f"embedder: {json.dumps(gallery.embedder, sort_keys=True)}")
    ids, m = gallery.pairwise()
    width = max(max(len(p) for p in ids), 5)
    typer.echo("similarity (off-diagonal: max cosine between two workers' views; diagonal: min between a worker's own views)")
    typer.echo(f"  {'':<{width}}  {'views':>5}  " + "  ".join(f"{p[:6]:>6}" for p in ids))
    for i, p in enumerate(ids):
        typer.echo(f"  {p:<{width}}  {counts[p]:>5}  " + "  ".join(f"{m[i, j]:6.3f}" for j in range(len(ids))))
    if len(ids) > 1:
        off = m.copy()
        np.fill_diagonal(off, -np.inf)
        i, j = np.unravel_index(int(off.argmax()), off.shape)
        k = int(m.diagonal().argmin())
        typer.echo(f"most alike: {ids[i]} and {ids[j]} ({m[i, j]:.3f}); least self-similar: {ids[k]} ({m[k, k]:.3f})")
