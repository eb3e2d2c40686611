"""Play a :class:`~pomona.viz.live_sources.Scene` into a sink at a multiple of real time.

Frame ``i`` (log time ``t_i``) is written when the wall clock reaches
``w_0 + (t_i - t_0) / rate`` (``w_0``: when the first frame was written); ``rate = 0``
writes as fast as the pipeline goes. The pipeline's own time counts against the
schedule: when it is slower than ``rate`` × real time, frames go out late (never
skipped) and :attr:`PlayStats.max_lag_s` says by how much. Before each frame the
sink is told the stream time (``broadcast_time``, when it has one), so the Foxglove
timeline follows the recording's clock.

The sink needs ``add_topic(topic, msgtype, latched=...)`` and ``write(topic, stamp_ns, msg)``
(:class:`~pomona.viz.live.FoxgloveSink`, or :class:`~pomona.io.writer.BagWriter`).
Ctrl-C during play stops it cleanly: :func:`play` returns with ``stopped = "interrupted"``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class PlayStats:
    """What :func:`play` sent: frames, messages, CDR bytes (when the sink counts them), times and why it stopped.

    ``stream_s`` is the recording time covered, ``wall_s`` the time taken, ``max_lag_s``
    the latest a frame went out after its slot; ``stopped`` is ``end``, ``max-seconds``
    or ``interrupted``.
    """

    frames: int = 0
    messages: int = 0
    bytes: int = 0
    stream_s: float = 0.0
    wall_s: float = 0.0
    max_lag_s: float = 0.0
    passes: int = 0
    stopped: str = "end"
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def messages_per_s(self) -> float:
        """Messages written per wall-clock second."""
        return self.messages / self.wall_s if self.wall_s > 0 else 0.0


def declare(scene, sink) -> None:
    """Add every topic of ``scene`` to ``sink`` (latched where the scene says)."""
    for topic, (msgtype, latched) in scene.topics.items():
        sink.add_topic(topic, msgtype, latched=latched)


def play(scene, sink, *, rate: float = 1.0, max_seconds: float | None = None, loop: bool = False,
         progress: Callable[[PlayStats, dict], None] | None = None, progress_every_s: float = 1.0,
         clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
         declare_topics: bool = True) -> PlayStats:
    """Write ``scene``'s frames into ``sink`` paced at ``rate`` × real time; return the :class:`PlayStats`.

    ``max_seconds`` stops after that much recording time; ``loop`` starts the scene over
    at its end (the sink's ``clear_session`` resets the viewers) until stopped.
    ``progress(stats, scene.info)`` is called about every ``progress_every_s`` wall seconds.
    """
    if rate < 0:
        raise ValueError(f"rate must be >= 0 (0: as fast as possible), got {rate}")
    if declare_topics:
        declare(scene, sink)
    stats = PlayStats()
    start = clock()
    last_report = start
    tell_time = getattr(sink, "broadcast_time", None)
    try:
        while True:
            stats.passes += 1
            t0 = w0 = None
            for stamp, msgs in scene.frames():
                if t0 is None:
                    t0, w0 = stamp, clock()
                elapsed = (stamp - t0) * 1e-9
                if max_seconds is not None and elapsed > max_seconds:
                    stats.stopped = "max-seconds"
                    return stats
                if rate > 0:
                    due = w0 + elapsed / rate
                    wait = due - clock()
                    if wait > 0:
                        sleep(wait)
                    else:
                        stats.max_lag_s = max(stats.max_lag_s, -wait)
                if tell_time is not None:
                    tell_time(stamp)
                for topic, msg in msgs:
                    sink.write(topic, stamp, msg)
                    stats.counts[topic] = stats.counts.get(topic, 0) + 1
                stats.frames += 1
                stats.messages += len(msgs)
                stats.stream_s = max(stats.stream_s, elapsed)
                now = clock()
                stats.wall_s = now - start
                stats.bytes = int(getattr(sink, "bytes", 0))
                if progress is not None and now - last_report >= progress_every_s:
                    last_report = now
                    progress(stats, scene.info)
            if not loop or t0 is None:
                return stats
            clear = getattr(sink, "clear_session", None)
            if clear is not None:
                clear()
    except KeyboardInterrupt:
        stats.stopped = "interrupted"
        return stats
    finally:
        stats.wall_s = clock() - start
        stats.bytes = int(getattr(sink, "bytes", 0))
