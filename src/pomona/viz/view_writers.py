"""Where the seed-002 display goes: a streamed GIF, an MP4 through imageio-ffmpeg, a PNG still, a live window."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from pomona.errors import InputError
from pomona.viz.view_render import TrackView

FORMATS = (".gif", ".mp4", ".png")

class GifStream:
    """Write an animated GIF one frame at a time (nothing but the previous frame kept in memory).

    Each frame is the rectangle that changed since the previous frame, quantised to its
    own 256-colour palette (no dithering: flat map colours stay flat) and placed over it
    (disposal "do not dispose"). Frame delays are whole centiseconds, spread so the clip
    keeps ``fps`` on average.
    """

    def __init__(self, path: str | Path, fps: float, loop: int = 0) -> None:
        if not fps > 0:
            raise ValueError(f"fps must be > 0, got {fps}")
        self.path = Path(path)
        self.fps = float(fps)
        self.loop = loop
        self.frames = 0
        self._fp = open(self.path, "wb")  # noqa: SIM115 — closed in close()
        self._prev: np.ndarray | None = None
        self._cs = 0  # centiseconds written

    def add(self, rgb: np.ndarray) -> None:
        """Append one frame ``(H, W, 3|4)`` uint8 (alpha ignored)."""
        from PIL import GifImagePlugin, Image

        rgb = np.ascontiguousarray(rgb[..., :3])
        if self._prev is None:
            h, w = rgb.shape[:2]
            head = b"GIF89a" + w.to_bytes(2, "little") + h.to_bytes(2, "little") + b"\x00\x00\x00"
            head += b"!\xff\x0bNETSCAPE2.0\x03\x01" + int(self.loop).to_bytes(2, "little") + b"\x00"
            self._fp.write(head)
            y0, y1, x0, x1 = 0, h, 0, w
        else:
            if rgb.shape != self._prev.shape:
                raise ValueError(f"GIF frames must keep their size: {self._prev.shape[:2]} then {rgb.shape[:2]}")
            diff = np.any(rgb != self._prev, axis=2)
            rows, cols = np.flatnonzero(diff.any(axis=1)), np.flatnonzero(diff.any(axis=0))
            if len(rows):
                y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            else:
                y0, y1, x0, x1 = 0, 1, 0, 1
        im = Image.fromarray(rgb[y0:y1, x0:x1]).quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        cs = round((self.frames + 1) * 100 / self.fps) - self._cs
        cs = max(cs, 2)  # viewers treat delays under 2 cs as 10 cs
        self._cs += cs
        for chunk in GifImagePlugin.getdata(im, (int(x0), int(y0)), duration=cs * 10, disposal=1, include_color_table=True):
            self._fp.write(chunk)
        self._prev = rgb.copy()
        self.frames += 1

    def close(self) -> None:
        """Finish the file (a GIF with no frame is removed: it would not be valid)."""
        if self._fp.closed:
            return
        self._fp.write(b";")
        self._fp.close()
        if self.frames == 0:
            self.path.unlink(missing_ok=True)


class GifSink:
    def __init__(self, view: TrackView, path: Path, fps: float) -> None:
        self.view, self.gif = view, GifStream(path, fps)

    def add(self) -> None:
        self.gif.add(self.view.render())

    def close(self) -> None:
        self.gif.close()


class Mp4Sink:
    """H.264 MP4 through the ffmpeg binary of imageio-ffmpeg, fed the rendered pixels frame by frame.

    (Not matplotlib's ``FFMpegWriter``: its ``grab_frame`` redraws the whole figure with
    ``savefig``, which would undo the blitting; this is the same ffmpeg, fed the pixels.)
    """

    def __init__(self, view: TrackView, path: Path, fps: float) -> None:
        self.view, self.path, self.fps, self.gen = view, path, fps, None

    def add(self) -> None:
        pixels = self.view.render()
        pixels = np.ascontiguousarray(pixels[: pixels.shape[0] // 2 * 2, : pixels.shape[1] // 2 * 2])  # yuv420p: even
        if self.gen is None:  # start ffmpeg at the first frame: no frame, no (invalid) file
            import imageio_ffmpeg

            h, w = pixels.shape[:2]
            self.gen = imageio_ffmpeg.write_frames(
                str(self.path), (w, h), pix_fmt_in="rgba", fps=self.fps, codec="libx264", quality=None,
                macro_block_size=2, ffmpeg_log_level="error",
                output_params=["-crf", "23", "-preset", "veryfast", "-movflags", "+faststart"])
            self.gen.send(None)
        self.gen.send(pixels)

    def close(self) -> None:
        if self.gen is not None:
            self.gen.close()


class PngSink:
    """A still of the last frame (trails of the frames before it included)."""

    def __init__(self, view: TrackView, path: Path, fps: float) -> None:
        self.view, self.path, self.any = view, path, False

    def add(self) -> None:
        self.any = True

    def close(self) -> None:
        if self.any:
            self.view.save_png(self.path)


SINKS = {".gif": GifSink, ".mp4": Mp4Sink, ".png": PngSink}


def check_out(out: str | Path) -> Path:
    out = Path(out)
    if out.suffix.lower() not in SINKS:
        raise InputError(f"cannot write a {out.suffix or 'suffix-less'} file: the view is written as "
                         f"{', '.join(FORMATS)} (animated GIF, H.264 MP4, or a still of the last frame)", path=out)
    if not out.parent.exists():
        raise InputError("the output's folder does not exist", path=out)
    return out


def has_display() -> bool:
    """True when a window can be opened (``DISPLAY`` or ``WAYLAND_DISPLAY`` is set)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def live_figure(size: tuple[int, int], dpi: int):
    """A pyplot figure in a window (an interactive backend, interactive mode on), or an InputError."""
    if not has_display():
        raise InputError("no display for a live view (DISPLAY and WAYLAND_DISPLAY are unset): "
                         "write the view to a file instead, e.g. --out view.gif or view.mp4")
    import matplotlib
    import matplotlib.pyplot as plt

    interactive = ("QtAgg", "TkAgg", "GTK4Agg", "GTK3Agg", "WXAgg", "MacOSX")
    current = matplotlib.get_backend()
    candidates = ([current] if current.lower() in {b.lower() for b in interactive} else []) + list(interactive)
    for name in candidates:
        try:
            plt.switch_backend(name)
            fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
        except Exception:  # noqa: BLE001 — toolkit missing or no connection to the display: try the next
            continue
        plt.ion()
        fig.show()
        return fig
    raise InputError("could not open a window (no usable Qt, Tk, GTK or wx matplotlib backend on this display): "
                     "write the view to a file instead, e.g. --out view.gif")


class LiveSink:
    def __init__(self, view: TrackView, fps: float) -> None:
        self.view, self.period, self.next = view, 1.0 / fps, time.perf_counter()
        self.closed = False

    def add(self) -> None:
        import matplotlib.pyplot as plt

        if not plt.fignum_exists(self.view.fig.number):
            self.closed = True
            return
        self.view.fig.canvas.draw_idle()
        self.next += self.period
        plt.pause(max(0.001, self.next - time.perf_counter()))

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.ioff()
        if plt.fignum_exists(self.view.fig.number):
            plt.show()  # keep the last frame up until the window is closed
