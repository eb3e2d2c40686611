"""``pomona view --live SOURCE``: stream a recording's (or a scenario's) results to the Foxglove app.

A thin shell over :mod:`pomona.viz.live_sources` (SOURCE → scene), :mod:`pomona.viz.live_play`
(pacing) and :class:`pomona.viz.live.FoxgloveSink` (the WebSocket server and MCAP
recording); see ``docs/live.md``. Registered on the top-level app as ``pomona view``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import clean_errors

NOT_LIVE = ("`pomona view` streams to the Foxglove app: pass --live (e.g. `pomona view --live kitchen-counting`). "
            "For a GIF, MP4 or PNG of people tracking use `pomona people view INPUT --model legs --out view.gif`; "
            "for an MCAP file without a viewer, `pomona people track INPUT --model legs --out t.csv --mcap-out t.mcap`.")


def _say(text: str) -> None:
    typer.echo(text, err=True)


def _sim_progress(quiet: bool):
    """A progress callback for the simulator: a line at every quarter (none with ``quiet``)."""
    if quiet:
        return None
    state = {"last": 0}

    def tick(done: int, total: int) -> None:
        """Print a line when another quarter of the scans is done."""
        quarter = 4 * done // max(total, 1)
        if quarter > state["last"]:
            state["last"] = quarter
            _say(f"  simulated {done}/{total} scans")

    return tick


def _progress_line(stats, info: dict) -> str:
    parts = [f"t {stats.stream_s:6.1f} s", f"{stats.messages:,} messages ({stats.messages_per_s:,.0f}/s)"]
    for key, label in (("scans", "scans"), ("tracks", "tracks"), ("present", "people"), ("state", "state"),
                       ("frames", "roll sweeps"), ("lines", "lines"), ("trunks", "trunks shown")):
        if key in info:
            parts.append(f"{label} {info[key]}")
    if stats.max_lag_s > 0.25:
        parts.append(f"behind by up to {stats.max_lag_s:.1f} s")
    return "  " + ", ".join(parts)


@clean_errors
def view(
    source: Annotated[str, typer.Argument(help="A recording (.bag, .mcap, .db3, bag folder, URG CSV) or a simulator scenario (a name from `pomona scenarios`, or a scenario YAML).")],
    live: Annotated[bool, typer.Option("--live", help="Stream to the Foxglove app over its WebSocket protocol (required for now).")] = False,
    host: Annotated[str, typer.Option("--host", help="Address to listen on (loopback by default; 0.0.0.0 exposes it to the network).")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", min=0, max=65535, help="Port to listen on (0: any free port).")] = 8765,
    mcap: Annotated[Optional[Path], typer.Option("--mcap", help="Also record the stream to this .mcap file.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace the --mcap file if it exists.")] = False,
    rate: Annotated[float, typer.Option("--rate", min=0.0, help="Speed as a multiple of real time (0: as fast as possible).")] = 1.0,
    pipeline: Annotated[str, typer.Option("--pipeline", help="auto (from the recording), people, rows (rolling lidar) or trunks (side-scanning lidar).")] = "auto",
    model: Annotated[Optional[str], typer.Option("--model", "-m", help="People: a model file or a shipped model, torso or legs (default: torso for a lidar ≥ 0.9 m up in TF, else legs).")] = None,
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic", help="LaserScan topic (default: the only one).")] = None,
    follow: Annotated[Optional[bool], typer.Option("--follow/--no-follow", help="People: also run the follower and stream its target and state (default: on for closed-loop scenarios).")] = None,
    odom_topic: Annotated[Optional[str], typer.Option("--odom-topic", help="People: track in this Odometry topic's frame (moving robot); trunks: the vehicle poses.")] = None,
    fixed_frame: Annotated[Optional[str], typer.Option("--fixed-frame", help="People: track in this TF frame (e.g. odom).")] = None,
    max_seconds: Annotated[Optional[float], typer.Option("--max-seconds", "--duration", min=0.0, help="Stop after this many seconds of recording time (a scenario is simulated only that long).")] = None,
    loop: Annotated[bool, typer.Option("--loop", help="Start over at the end until Ctrl-C (not with --mcap).")] = False,
    wait: Annotated[bool, typer.Option("--wait/--no-wait", help="Wait for a viewer to subscribe before streaming.")] = True,
    hold: Annotated[bool, typer.Option("--hold", help="Keep serving after the end until Ctrl-C.")] = False,
    seed: Annotated[int, typer.Option("--seed", help="Scenario sources: random seed.")] = 0,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Scenario sources: override a scenario value, e.g. --set lidar.profile=hokuyo_ust30lx.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines.")] = False,
) -> None:
    """Stream scan, clusters, tracks, target, trunks or navigation lines to Foxglove (Open connection → Foxglove WebSocket)."""
    import tempfile
    import time

    from pomona.errors import InputError, PomonaError

    if not live:
        raise PomonaError(NOT_LIVE)
    if loop and mcap is not None:
        raise InputError("--loop repeats the stream, which an MCAP cannot hold in time order: drop --loop or --mcap")
    from pomona.viz.live import FoxgloveSink, import_foxglove
    from pomona.viz.live_play import declare, play
    from pomona.viz.live_sources import is_scenario, open_scene, resolve_source

    import_foxglove()  # a missing extra fails before any simulation
    with tempfile.TemporaryDirectory(prefix="pomona-view-") as tmp:
        if is_scenario(source) and not quiet:
            _say(f"simulating {source}" + (f" for {max_seconds:g} s" if max_seconds is not None else "") + " …")
        src = resolve_source(source, tmp, seed=seed, duration=max_seconds if is_scenario(source) else None,
                             overrides=overrides or [], model=model, progress=_sim_progress(quiet))
        if not quiet:
            _say(f"reading {src.path.name} …")
        scene = open_scene(src, kind=pipeline, model=model, scan_topic=scan_topic, follow=follow,
                           odom_topic=odom_topic, fixed_frame=fixed_frame)
        with FoxgloveSink(host=host, port=port, mcap=mcap, overwrite=overwrite) as sink:
            declare(scene, sink)
            typer.echo(f"serving {scene.description}")
            typer.echo(f"open Foxglove → Open connection → Foxglove WebSocket → {sink.url}")
            typer.echo(f"topics: {', '.join(scene.topics)}")
            stats = None
            try:
                if wait:
                    _say("waiting for a viewer to subscribe (Ctrl-C to stop; --no-wait starts at once) …")
                    sink.wait_for_subscriber()
                stats = play(scene, sink, rate=rate, max_seconds=max_seconds, loop=loop, declare_topics=False,
                             progress=None if quiet else (lambda s, i: _say(_progress_line(s, i))),
                             progress_every_s=2.0)
                if hold and stats.stopped != "interrupted":
                    _say("end of the stream; still serving (Ctrl-C to stop) …")
                    while True:  # nothing more to send; a viewer that joins now still gets the latched topics
                        sink.refresh()
                        time.sleep(0.2)
            except KeyboardInterrupt:
                pass
        if stats is None:
            typer.echo("stopped before streaming")
        else:
            why = {"end": "end of the recording", "max-seconds": f"--max-seconds {max_seconds}",
                   "interrupted": "Ctrl-C"}[stats.stopped]
            size = f"{stats.bytes / 1e6:.1f} MB" if sink.subscriptions or mcap is not None else "no viewer subscribed"
            typer.echo(f"streamed {stats.messages:,} messages ({size}) in {stats.frames:,} frames: "
                       f"{stats.stream_s:.1f} s of recording in {stats.wall_s:.1f} s ({stats.messages_per_s:,.0f} messages/s); "
                       f"stopped: {why}")
        if mcap is not None:
            n = sum(sink.counts.values())
            typer.echo(f"wrote {mcap}: {n:,} messages on {sum(1 for c in sink.counts.values() if c)} topics")
