"""A Foxglove WebSocket client for the tests and ``benchmarks/bench_live.py``: handshake, subscribe, collect frames."""

from __future__ import annotations

import json
import struct
import threading
import time

from websockets.sync.client import connect

from pomona.viz.live import SUBPROTOCOL

KITCHEN_SCANS = 40  # kitchen-counting: a Hokuyo UST-30LX at 40 Hz, 1 s
PEOPLE_TOPICS = {"/scan": "sensor_msgs/msg/LaserScan", "/people/clusters": "visualization_msgs/msg/MarkerArray",
                 "/people/detections": "geometry_msgs/msg/PoseArray", "/people/tracks": "geometry_msgs/msg/PoseArray",
                 "/people/markers": "visualization_msgs/msg/MarkerArray", "/tf": "tf2_msgs/msg/TFMessage",
                 "/tf_static": "tf2_msgs/msg/TFMessage"}


class Client:
    """A Foxglove WebSocket client on a thread: handshake, subscribe to every channel, collect binary frames."""

    def __init__(self, url: str) -> None:
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=5).__enter__()
        self.server_info = json.loads(self.ws.recv(timeout=5))
        adv = json.loads(self.ws.recv(timeout=5))  # the SDK advertises every channel in one message
        assert adv["op"] == "advertise", adv
        self.channels: dict[int, dict] = {c["id"]: c for c in adv["channels"]}
        self.sub_topic = {i: c["topic"] for i, c in enumerate(self.channels.values(), start=1)}
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": cid} for i, cid in enumerate(self.channels, start=1)]}))
        self.messages: list[tuple[str, int, bytes]] = []
        self.times: list[int] = []
        self.other: list = []
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            while True:
                frame = self.ws.recv(timeout=3)
                if isinstance(frame, str):
                    self.other.append(json.loads(frame))
                elif frame[0] == 0x01:  # MessageData
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    self.messages.append((self.sub_topic[sub], log_time, bytes(frame[13:])))
                elif frame[0] == 0x02:  # Time
                    self.times.append(struct.unpack_from("<Q", frame, 1)[0])
                else:
                    self.other.append(frame)
        except (TimeoutError, ConnectionClosed):
            pass

    def wait(self, n: int, timeout: float = 10.0) -> None:
        """Until ``n`` messages have arrived (or ``timeout`` s)."""
        end = time.monotonic() + timeout
        while len(self.messages) < n and time.monotonic() < end:
            time.sleep(0.02)

    def close(self) -> None:
        self.ws.close()
        self._thread.join(5)

    def of(self, topic: str) -> list[tuple[int, bytes]]:
        return [(t, p) for name, t, p in self.messages if name == topic]


def wait_subscribed(sink, n: int, timeout: float = 10.0) -> None:
    """Until the sink's server has registered ``n`` channel subscriptions (they arrive on its own thread)."""
    end = time.monotonic() + timeout
    while sink.subscriptions < n and time.monotonic() < end:
        time.sleep(0.01)
    assert sink.subscriptions >= n, f"{sink.subscriptions} of {n} subscriptions registered"
