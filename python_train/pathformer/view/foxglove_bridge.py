"""A live Foxglove bridge: the bus's channels on a Foxglove WebSocket server (foxglove-sdk).

  pathformer-view --foxglove                 # ws://127.0.0.1:8765, beside the page
  pathformer-view --foxglove --foxglove-port 9001

The channels and schemas are those of a recording (record.py): topic = the LCM channel name,
message encoding `json`, schema encoding `jsonschema` from lcm_json (LCM fingerprint and .lcm
definition inside), `<topic>/undecodable` for datagrams that did not decode. So a Foxglove layout
made on a recording works live and the other way round. Loopback only unless configured.
Beside them, the standard Foxglove topics of foxglove_std.py (SceneUpdate, PointCloud,
FrameTransform, Log), which Foxglove's panels draw with no custom layout.

Cost: a message is converted only when a client is subscribed to its channel; depth frames are
passed at most depth_max_hz (the JSON of one RGB-D frame is about half a megabyte); the standard
topics are converted only while a client subscribes to one of them.
"""
from __future__ import annotations

import base64
import collections
import json
import threading
import time

from ..sim import lcm_types
from . import foxglove_std, lcm_json
from .record import UNDECODABLE_SCHEMA, UNDECODABLE_SUFFIX, channel_types

DEFAULT_PORT = 8765


class FoxgloveBridge:
    """on_message (from the LCM thread) is thread-safe and never raises."""

    def __init__(self, cfg, host: str = "127.0.0.1", port: int = DEFAULT_PORT, depth_max_hz: float = 2.0,
                 chain=None, view_cfg=None):
        import foxglove
        import foxglove.channels as fch
        self.types = channel_types(cfg)
        self.ctx = foxglove.Context()
        self.server = foxglove.start_server(name="pathformer-view", host=host, port=port, context=self.ctx)
        self.port = self.server.port
        raw_schema = foxglove.Schema(name="pathformer.undecodable_datagram", encoding="jsonschema",
                                     data=UNDECODABLE_SCHEMA)
        self.chans, self.raw = {}, {}
        for key, (name, t) in self.types.items():
            fp = getattr(lcm_types.load(), t)._get_packed_fingerprint().hex()
            self.chans[key] = foxglove.Channel(
                name, message_encoding="json", context=self.ctx,
                schema=foxglove.Schema(name=lcm_json.schema_name(t), encoding="jsonschema", data=lcm_json.json_schema(t)),
                metadata={"lcm_type": lcm_json.schema_name(t), "lcm_fingerprint": fp})
            self.raw[key] = foxglove.Channel(name + UNDECODABLE_SUFFIX, message_encoding="json", schema=raw_schema,
                                             context=self.ctx)
        # The standard topics: one converter, its own rate limits (by receive time).
        self.std = foxglove_std.StandardTopics(chain, view_cfg or foxglove_std.ViewConfig(), depth_max_hz=depth_max_hz)
        self.std_chans = {topic: getattr(fch, cls.__name__ + "Channel")(topic, context=self.ctx)
                          for topic, cls in foxglove_std.topics().items()}
        self.depth_min_period_s = 1.0 / depth_max_hz if depth_max_hz > 0 else 0.0
        self._last_depth = -1e9
        self._lock = threading.Lock()
        self.published: collections.Counter = collections.Counter()
        self.error = ""

    def on_message(self, key: str, data: bytes) -> None:
        ch = self.chans.get(key)
        if ch is None:
            return
        try:
            self._standard(key, data)
            t = self.types[key][1]
            if not (ch.has_sinks() or self.raw[key].has_sinks()):
                return
            if key == "depth_frame":
                now = time.monotonic()
                with self._lock:
                    if now - self._last_depth < self.depth_min_period_s:
                        return
                    self._last_depth = now
            try:
                payload = json.dumps(lcm_json.to_json(t, getattr(lcm_types.load(), t).decode(data)),
                                     separators=(",", ":")).encode()
                out = ch
            except Exception as e:
                payload = json.dumps({"data": base64.b64encode(bytes(data)).decode(),
                                      "error": f"{type(e).__name__}: {e}"[:200]}).encode()
                out = self.raw[key]
            out.log(payload, log_time=time.time_ns())
            with self._lock:
                self.published[out.topic()] += 1
        except Exception as e:     # never into the LCM thread
            self.error = f"{type(e).__name__}: {e}"[:200]

    def _standard(self, key: str, data: bytes) -> None:
        if not any(c.has_sinks() for c in self.std_chans.values()):
            return
        now = time.time_ns()
        for topic, msg in self.std.convert(key, data, now):   # never raises; rejects are counted
            self.std_chans[topic].log(msg, log_time=now)
            with self._lock:
                self.published[topic] += 1

    def stop(self) -> None:
        try:
            self.server.stop()
        except Exception:
            pass
