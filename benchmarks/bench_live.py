"""Throughput of the live Foxglove view (`pomona view --live`, issue 8): messages/s through the WebSocket.

Simulates ``kitchen-counting`` (a Hokuyo UST-30LX at 40 Hz, 1,081 beams), builds the
people scene (detection, tracking, clusters, markers), and plays it as fast as
possible (``rate=0``):

* **pipeline only** — into a sink that drops everything (detection + tracking + messages);
* **WebSocket** — into a :class:`~pomona.viz.live.FoxgloveSink` with one real WebSocket
  client (``tests/viz/live_client.py``) subscribed to every channel;
* **WebSocket + MCAP** — the same, also recording to an MCAP file.

    .venv/bin/python benchmarks/bench_live.py --duration 20
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


class NullSink:
    """Accepts the BagWriter interface and keeps nothing."""

    def add_topic(self, topic, msgtype, *, latched=False) -> None:
        """Nothing to set up."""

    def write(self, topic, stamp_ns, msg) -> None:
        """Drop the message."""


def main() -> None:
    """Simulate, then time the three ways and print a table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario
    from pomona.viz.live import FoxgloveSink
    from pomona.viz.live_play import declare, play
    from pomona.viz.live_sources import Source, open_scene
    from tests.viz.live_client import Client, wait_subscribed

    tmp = Path(tempfile.mkdtemp())
    bag = tmp / "kitchen.mcap"
    simulate(load_scenario("kitchen-counting"), args.seed, bag, duration=args.duration)
    print(f"| way | messages | MB of CDR | wall (s) | messages/s | × real time ({args.duration:g} s) |")
    print("|---|---|---|---|---|---|")
    for way in ("pipeline only", "WebSocket", "WebSocket + MCAP"):
        scene = open_scene(Source(bag))
        client = None
        if way == "pipeline only":
            t = time.perf_counter()
            stats = play(scene, NullSink(), rate=0)
            wall, mb = time.perf_counter() - t, float("nan")
        else:
            mcap = tmp / f"live{time.monotonic_ns()}.mcap" if "MCAP" in way else None
            with FoxgloveSink(port=0, mcap=mcap) as sink:
                declare(scene, sink)
                client = Client(sink.url)
                sink.wait_for_subscriber(5)
                wait_subscribed(sink, len(client.channels))
                t = time.perf_counter()
                stats = play(scene, sink, rate=0, declare_topics=False)
                client.wait(stats.messages, 60)
                wall = time.perf_counter() - t
                mb = stats.bytes / 1e6
            client.close()
            if len(client.messages) != stats.messages:
                print(f"warning: the client got {len(client.messages)} of {stats.messages} messages")
        print(f"| {way} | {stats.messages:,} | {mb:.1f} | {wall:.2f} | {stats.messages / wall:,.0f} | "
              f"{args.duration / wall:.1f} |", flush=True)


if __name__ == "__main__":
    main()
