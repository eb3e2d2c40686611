"""The ReID gallery: every worker's appearance embeddings from several views (seed 001 §2.2.3, Figure 11).

Seed 001 photographs each worker from four directions before work, encodes every
image and stores the feature vectors labelled by person id and image index; a
candidate is compared with all of them by cosine similarity, and "the most
similar feature is selected and its ID is assigned" (Figure 14). :class:`Gallery`
holds person id → views ``(K, D)`` (unit vectors), the description of the
embedder that made them, and answers :meth:`Gallery.identify` with the best and
the runner-up person.

On disk a gallery is one ``.npz`` of plain arrays (``views`` ``(N, D)`` float32,
rows grouped by person in id order) and a JSON ``metadata`` string: schema
version, embedder description, person ids, views per person, and the Pomona
version that wrote it. It loads with ``np.load(allow_pickle=False)`` and is
validated (shapes, finiteness, unit norms) before use.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pomona.errors import ModelError

SCHEMA_VERSION = 1
MIN_VIEWS = 4  # seed 001 §2.2.3 / §3.2.2: each worker is sampled from four directions


class GalleryWarning(UserWarning):
    """A gallery works but is weaker than the seed's (a worker with fewer than four views)."""


@dataclass(frozen=True)
class Match:
    """The best person for an embedding and the runner-up (None, similarity −1: no other person)."""

    person: str
    similarity: float
    runner_up: str | None
    runner_up_similarity: float

    @property
    def margin(self) -> float:
        """How much the best person beats the runner-up (cosine)."""
        return self.similarity - self.runner_up_similarity


def _json_normal(desc: dict) -> dict:
    """The description as JSON would give it back (tuples → lists), so a saved and a live one compare equal."""
    try:
        return json.loads(json.dumps(desc, allow_nan=False, sort_keys=True))
    except (TypeError, ValueError) as exc:
        raise ModelError(f"embedder description {desc!r} is not JSON-able ({exc})") from None


def unit_vector(embedding, dim: int, what: str = "embedding") -> np.ndarray:
    """``embedding`` as a float32 ``(dim,)`` unit vector, or a ModelError saying what is wrong with it."""
    e = np.asarray(embedding, dtype=np.float32)
    if e.ndim != 1 or e.shape[0] != dim:
        raise ModelError(f"{what} has shape {e.shape}; this gallery's embedder gives ({dim},)")
    n = float(np.linalg.norm(e)) if np.all(np.isfinite(e)) else float("nan")
    if not np.isfinite(n) or n == 0.0:
        raise ModelError(f"{what} is {'zero' if n == 0.0 else 'not finite'}")
    return e if abs(n - 1.0) <= 1e-6 else e / np.float32(n)  # an embedder's unit output is kept bit for bit


class Gallery:
    """Person id → ``(K, D)`` unit embeddings made by one embedder (its ``describe()`` is kept)."""

    def __init__(self, embedder: dict, dim: int) -> None:
        self.embedder = _json_normal(embedder)
        self.dim = int(dim)
        if self.dim < 1:
            raise ModelError(f"embedding size {dim} must be positive")
        self._views: dict[str, list[np.ndarray]] = {}
        self._stack: tuple[np.ndarray, np.ndarray, list[str]] | None = None

    @classmethod
    def for_embedder(cls, embedder) -> Gallery:
        """An empty gallery for the embeddings of ``embedder`` (anything with ``dim`` and ``describe()``)."""
        return cls(embedder.describe(), embedder.dim)

    # ------------------------------------------------------------------ contents
    @property
    def persons(self) -> list[str]:
        """The person ids, sorted."""
        return sorted(self._views)

    def views(self, person: str) -> np.ndarray:
        """``(K, D)`` float32 views of ``person`` (ModelError: not in the gallery)."""
        if person not in self._views:
            raise ModelError(f"person {person!r} is not in the gallery (it has {self.persons})")
        return np.stack(self._views[person])

    def view_counts(self) -> dict[str, int]:
        """Views per person."""
        return {p: len(self._views[p]) for p in self.persons}

    def __len__(self) -> int:
        """Number of persons."""
        return len(self._views)

    def add(self, person: str, embedding) -> None:
        """Add one view of ``person`` (normalised to unit length; ModelError: wrong size or not finite)."""
        person = str(person)
        if not person or person != person.strip():
            raise ModelError(f"person id {person!r} must be non-empty without surrounding spaces")
        self._views.setdefault(person, []).append(unit_vector(embedding, self.dim, f"a view of {person!r}"))
        self._stack = None

    def short_persons(self, min_views: int = MIN_VIEWS) -> dict[str, int]:
        """Persons with fewer than ``min_views`` views (seed 001: four), with their counts."""
        return {p: n for p, n in self.view_counts().items() if n < min_views}

    def warn_short(self, min_views: int = MIN_VIEWS) -> list[str]:
        """Warn (:class:`GalleryWarning`) for each person with fewer than ``min_views`` views; the messages."""
        msgs = [f"person {p!r} has {n} view{'s' if n != 1 else ''}; seed 001 samples {min_views} directions "
                "(fewer views: a turned worker may not be re-identified)" for p, n in self.short_persons(min_views).items()]
        for m in msgs:
            warnings.warn(m, GalleryWarning, stacklevel=2)
        return msgs

    # ------------------------------------------------------------------ matching
    def _stacked(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """All views ``(N, D)``, the start row of each person's block, and the ids (cached until the next add)."""
        if not self._views:
            raise ModelError("the gallery is empty: add at least one view of one person")
        if self._stack is None:
            ids = self.persons
            counts = np.array([len(self._views[p]) for p in ids])
            starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
            self._stack = (np.concatenate([np.stack(self._views[p]) for p in ids]), starts, ids)
        return self._stack

    def person_similarities(self, embedding) -> dict[str, float]:
        """Per person, the maximum cosine similarity over their views (seed 001 Figure 14)."""
        e = unit_vector(embedding, self.dim)
        views, starts, ids = self._stacked()
        best = np.maximum.reduceat(views @ e, starts)
        return {p: float(s) for p, s in zip(ids, best)}

    def similarity(self, embedding, person: str) -> float:
        """The maximum cosine similarity of ``embedding`` to the views of ``person``."""
        return float(np.max(self.views(person) @ unit_vector(embedding, self.dim)))

    def identify(self, embedding) -> Match:
        """The person whose most similar view is the most similar overall, and the runner-up person."""
        sims = self.person_similarities(embedding)
        order = sorted(sims, key=lambda p: (-sims[p], p))
        best = order[0]
        second = order[1] if len(order) > 1 else None
        return Match(best, sims[best], second, sims[second] if second is not None else -1.0)

    def pairwise(self) -> tuple[list[str], np.ndarray]:
        """Ids and the ``(P, P)`` matrix: off-diagonal the max cosine between two persons' views (how alike the
        two workers can look); on the diagonal the min cosine between a person's own views (1 with one view)."""
        views, starts, ids = self._stacked()
        sim = views @ views.T
        ends = list(starts[1:]) + [len(views)]
        m = np.empty((len(ids), len(ids)))
        for i, (a0, a1) in enumerate(zip(starts, ends)):
            for j, (b0, b1) in enumerate(zip(starts, ends)):
                block = sim[a0:a1, b0:b1]
                m[i, j] = block.min() if i == j else block.max()
        return ids, m

    def check_embedder(self, embedder) -> None:
        """ModelError unless ``embedder`` (``dim``, ``describe()``) is the one this gallery was built with."""
        if int(embedder.dim) != self.dim:
            raise ModelError(f"the embedder gives {embedder.dim}-D embeddings; the gallery holds {self.dim}-D ones")
        live = _json_normal(embedder.describe())
        if live != self.embedder:
            diff = sorted(k for k in set(live) | set(self.embedder) if live.get(k) != self.embedder.get(k))
            raise ModelError("the embedder differs from the gallery's in " + ", ".join(
                f"{k} ({live.get(k)!r} here, {self.embedder.get(k)!r} in the gallery)" for k in diff))

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the gallery as one ``.npz`` (arrays + a JSON metadata string; no pickle)."""
        from pomona import __version__

        views, _, ids = self._stacked()
        meta = {"schema_version": SCHEMA_VERSION, "kind": "pomona-reid-gallery", "embedder": self.embedder,
                "dim": self.dim, "persons": ids, "views_per_person": [len(self._views[p]) for p in ids],
                "created_by": f"pomona {__version__}"}
        path = Path(path)
        with path.open("wb") as fh:
            np.savez(fh, views=views.astype(np.float32), metadata=np.array(json.dumps(meta, sort_keys=True)))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Gallery:
        """Read and validate a gallery written by :meth:`save` (ModelError naming the file and the problem)."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: gallery file not found")
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except Exception as exc:  # not a zip, a truncated zip, a pickled array: all refused the same way
            raise ModelError(f"{path}: not a readable gallery .npz ({type(exc).__name__}: {exc})") from None

        def bad(detail: str) -> ModelError:
            return ModelError(f"{path}: {detail}")

        if "metadata" not in arrays or "views" not in arrays:
            raise bad(f"expected arrays 'views' and 'metadata', found {sorted(arrays)}")
        try:
            meta = json.loads(str(arrays["metadata"][()]))
        except (ValueError, TypeError) as exc:
            raise bad(f"metadata is not JSON ({exc})") from None
        if not isinstance(meta, dict) or meta.get("schema_version") != SCHEMA_VERSION:
            got = meta.get("schema_version") if isinstance(meta, dict) else None
            raise bad(f"gallery schema version {got!r}; this Pomona reads version {SCHEMA_VERSION}")
        try:
            ids, counts, dim, embedder = meta["persons"], meta["views_per_person"], meta["dim"], meta["embedder"]
        except KeyError as exc:
            raise bad(f"metadata lacks {exc}") from None
        if (not isinstance(ids, list) or not isinstance(counts, list) or len(ids) != len(counts)
                or not all(isinstance(p, str) for p in ids) or len(set(ids)) != len(ids)):
            raise bad("metadata 'persons' and 'views_per_person' must be lists of the same length, ids unique strings")
        if not ids:
            raise bad("the gallery has no persons")
        if not all(isinstance(n, int) and n >= 1 for n in counts):
            raise bad(f"every person needs at least one view (views_per_person {counts})")
        if not isinstance(dim, int) or not isinstance(embedder, dict):
            raise bad("metadata 'dim' must be an integer and 'embedder' a mapping")
        views = arrays["views"]
        if views.dtype != np.float32 or views.shape != (sum(counts), dim):
            raise bad(f"views are {views.dtype} {views.shape}; the metadata says float32 ({sum(counts)}, {dim})")
        if not np.all(np.isfinite(views)):
            raise bad("views contain NaN or inf")
        norms = np.linalg.norm(views, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-3):
            raise bad(f"views are not unit vectors (norms {norms.min():.4f}–{norms.max():.4f})")
        g = cls(embedder, dim)
        row = 0
        for p, n in zip(ids, counts):
            if not p or p != p.strip():
                raise bad(f"person id {p!r} must be non-empty without surrounding spaces")
            g._views[p] = list(views[row: row + n])  # validated above; kept bit for bit
            row += n
        return g


# ---------------------------------------------------------------------- building from photographs

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def _read_view(img_path: Path) -> tuple[np.ndarray, np.ndarray | None, object]:
    """``(rgb, depth or None, box or None)`` of one gallery photograph and its optional sidecars."""
    from PIL import Image, UnidentifiedImageError

    from pomona.errors import InputError
    from pomona.follow.rgbd.box import Box
    from pomona.follow.rgbd.frame import RgbdFrame

    try:
        with Image.open(img_path) as im:
            rgb = np.asarray(im.convert("RGB"))
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise InputError(f"not a readable image ({exc})", path=img_path) from None
    stem = img_path.with_suffix("")
    box = None
    box_path = stem.with_name(stem.name + ".box.json")
    if box_path.is_file():
        try:
            b = json.loads(box_path.read_text())
            box = Box(float(b["x"]), float(b["y"]), float(b["w"]), float(b["h"]))
        except (ValueError, KeyError, TypeError) as exc:
            raise InputError(f"expected {{\"x\", \"y\", \"w\", \"h\"}} in pixels ({type(exc).__name__}: {exc})",
                             path=box_path) from None
        except InputError as exc:
            raise InputError(exc.detail, path=box_path) from None
    depth = None
    npy, png = stem.with_name(stem.name + ".depth.npy"), stem.with_name(stem.name + ".depth.png")
    try:
        if npy.is_file():  # float32 metres
            dpath = npy
            depth = np.load(npy, allow_pickle=False).astype(np.float32)
        elif png.is_file():  # uint16 millimetres (RealSense's z16 convention)
            dpath = png
            with Image.open(png) as im:
                raw = np.asarray(im)
            if raw.dtype not in (np.uint16, np.int32, np.uint8) or raw.ndim != 2:
                raise InputError(f"expected a single-channel 16-bit depth image in mm, got {raw.dtype} {raw.shape}", path=png)
            depth = raw.astype(np.float32) / 1000.0
        if depth is not None:
            RgbdFrame(0, rgb, depth)  # the aligned-shape check
    except InputError as exc:
        raise InputError(exc.detail, path=dpath) from None
    except (OSError, ValueError) as exc:
        raise InputError(f"not a readable depth image ({exc})", path=dpath) from None
    return rgb, depth, box


def build_gallery_from_dir(root: str | Path, embedder, min_views: int = MIN_VIEWS) -> Gallery:
    """A gallery of ``root/<person_id>/*.png|jpg``: each image a view of that person (seed 001 Figure 11).

    The whole image is the person crop unless ``<name>.box.json`` gives ``{x, y, w, h}``; optional aligned depth
    ``<name>.depth.npy`` (float32 m) or ``<name>.depth.png`` (uint16 mm). A person with fewer than ``min_views``
    views gets a :class:`GalleryWarning`; no person directory or a person without images is an InputError.
    """
    from pomona.errors import InputError

    root = Path(root)
    if not root.is_dir():
        raise InputError("gallery directory not found", path=root)
    gallery = Gallery.for_embedder(embedder)
    person_dirs = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not person_dirs:
        raise InputError("no person directories (expected <root>/<person_id>/*.png|jpg)", path=root)
    for pdir in person_dirs:
        images = sorted(p for p in pdir.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
                        and not p.name.lower().endswith(".depth.png"))
        if not images:
            raise InputError(f"person {pdir.name!r} has no images (.png, .jpg)", path=pdir)
        for img in images:
            rgb, depth, box = _read_view(img)
            try:
                gallery.add(pdir.name, embedder.embed(rgb, depth, box))
            except InputError as exc:
                raise InputError(exc.detail, path=img) from None
    gallery.warn_short(min_views)
    return gallery
