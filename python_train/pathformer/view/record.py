"""Recordings of the bus: every channel of config/lcm_channels.yaml into an MCAP file, and back.

  python -m pathformer.view.record run.mcap [--duration-s 60] [--depth-max-hz 1]
  pathformer-view --record run.mcap          # the same while serving the page

File layout (MCAP, zstd-compressed chunks): one channel per LCM channel, topic = the LCM channel
name, message encoding `json`, schema encoding `jsonschema` with the schema of lcm_json (the LCM
type's fingerprint and .lcm definition inside it); log_time = receive time, publish_time = the
message's utime. A datagram that is not a valid message of its channel's type (a malformed sender,
garbage) goes to `<topic>/undecodable` with its bytes and the decode error, so that a replay
shows the same rejections as the live bus did. Depth frames are kept at most depth_max_hz (the
view draws at most 2 per second; the others are counted in the file's `pathformer.recording`
metadata). Foxglove and the `mcap` library open such a file with every channel's schema.
Beside them, the standard Foxglove topics of foxglove_std.py (SceneUpdate, PointCloud,
FrameTransform, Log; message and schema encoding `protobuf`), converted from what was recorded.

Reading is tolerant: a file whose writer was killed has no footer and may end inside a chunk;
read_recording returns every message before the damage and says where and why it stopped.
"""
from __future__ import annotations

import argparse
import base64
import dataclasses
import json
import signal
import sys
import threading
import time
from pathlib import Path

from ..sim import lcm_types
from ..sim.config import load_config
from . import foxglove_std, lcm_json

UNDECODABLE_SUFFIX = "/undecodable"
UNDECODABLE_SCHEMA = json.dumps({
    "type": "object", "title": "pathformer.undecodable_datagram",
    "description": "A datagram on an LCM channel that did not decode as the channel's type.",
    "properties": {"data": {"type": "string", "contentEncoding": "base64"}, "error": {"type": "string"}},
    "required": ["data", "error"]}).encode()
RECORDING_METADATA = "pathformer.recording"


def channel_types(cfg) -> dict[str, tuple[str, str]]:
    """{config key: (LCM channel name, LCM type name)}: the types of config/lcm_channels.yaml."""
    out = cfg.channel_types()
    for key, (_name, t) in out.items():
        if t not in lcm_json.structs():
            raise RuntimeError(f"channel {key}: no LCM type {t} in proto_lcm")
    return out


class Recorder:
    """Writes LCM datagrams into an MCAP file; on_message is thread-safe and never raises."""

    def __init__(self, path: Path, cfg, depth_max_hz: float = 1.0, chunk_size: int = 1 << 20, chain=None,
                 standard: bool = True):
        from mcap.writer import CompressionType, Writer
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="pathformer-view")
        self.types = channel_types(cfg)
        self.depth_min_period_ns = int(1e9 / depth_max_hz) if depth_max_hz > 0 else 0
        self._lock = threading.Lock()
        self._ids: dict[str, int] = {}
        self._raw_ids: dict[str, int] = {}
        raw_schema = self._w.register_schema("pathformer.undecodable_datagram", "jsonschema", UNDECODABLE_SCHEMA)
        for key, (name, t) in self.types.items():
            sid = self._w.register_schema(lcm_json.schema_name(t), "jsonschema", lcm_json.json_schema(t))
            fp = getattr(lcm_types.load(), t)._get_packed_fingerprint().hex()
            self._ids[key] = self._w.register_channel(name, "json", sid, {"lcm_type": lcm_json.schema_name(t),
                                                                          "lcm_fingerprint": fp})
            self._raw_ids[key] = self._w.register_channel(name + UNDECODABLE_SUFFIX, "json", raw_schema, {})
        # Standard topics: converted from the messages recorded (depth is decimated above already).
        self.std = foxglove_std.StandardTopics(chain, depth_max_hz=0.0, arm_max_hz=foxglove_std.RECORDING_ARM_MAX_HZ,
                                               cloud_stride_px=foxglove_std.RECORDING_CLOUD_STRIDE_PX) \
            if standard else None
        self._std_ids: dict[str, int] = {}
        if self.std is not None:
            schema_ids = {}
            for topic, cls in foxglove_std.topics().items():
                sc = cls.get_schema()
                if sc.name not in schema_ids:
                    schema_ids[sc.name] = self._w.register_schema(sc.name, sc.encoding, sc.data)
                self._std_ids[topic] = self._w.register_channel(topic, sc.encoding, schema_ids[sc.name], {})
        self.std_counts: dict[str, int] = {t: 0 for t in self._std_ids}
        self.counts = {k: {"received": 0, "recorded": 0, "skipped": 0, "undecodable": 0} for k in self.types}
        self._last_depth_ns = -1 << 62
        self._seq = 0
        self.closed = False
        self.error = ""

    def on_message(self, key: str, data: bytes, log_time_ns: int | None = None) -> None:
        if key not in self.types:
            return
        t_ns = time.time_ns() if log_time_ns is None else log_time_ns
        with self._lock:
            if self.closed:
                return
            c = self.counts[key]
            c["received"] += 1
            try:
                if key == "depth_frame":      # decimated before decoding: most frames cost nothing
                    if t_ns - self._last_depth_ns < self.depth_min_period_ns:
                        c["skipped"] += 1
                        return
                    self._last_depth_ns = t_ns
                t = self.types[key][1]
                try:
                    m = getattr(lcm_types.load(), t).decode(data)
                    payload = lcm_json.to_json(t, m)
                except Exception as e:   # not a message of this type: kept raw, replayed raw
                    c["undecodable"] += 1
                    self._seq += 1
                    self._w.add_message(self._raw_ids[key], t_ns, json.dumps(
                        {"data": base64.b64encode(bytes(data)).decode(), "error": f"{type(e).__name__}: {e}"[:200]}
                    ).encode(), t_ns, self._seq)
                    return
                utime = payload.get("utime")
                pub_ns = int(utime) * 1000 if isinstance(utime, int) and utime > 0 else t_ns
                self._seq += 1
                self._w.add_message(self._ids[key], t_ns, json.dumps(payload, separators=(",", ":")).encode(),
                                    pub_ns, self._seq)
                c["recorded"] += 1
                if self.std is not None:
                    for topic, msg in self.std.convert(key, data, t_ns):   # never raises
                        self._seq += 1
                        self._w.add_message(self._std_ids[topic], t_ns, msg.encode(), pub_ns, self._seq)
                        self.std_counts[topic] += 1
            except Exception as e:     # a full disk: say so on the page, keep the view running
                self.error = f"{type(e).__name__}: {e}"[:200]

    def close(self) -> None:
        with self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                self._w.add_metadata(RECORDING_METADATA, {
                    "counts": json.dumps(self.counts), "standard_counts": json.dumps(self.std_counts),
                    "standard_rejected": json.dumps(dict(self.std.errors) if self.std else {}),
                    "depth_max_hz": str(1e9 / self.depth_min_period_ns
                                                                           if self.depth_min_period_ns else 0)})
                self._w.finish()
            finally:
                self._f.close()


@dataclasses.dataclass
class Recording:
    """What read_recording found: messages in file order as (log_time_ns, key, LCM bytes)."""
    path: Path
    messages: list
    complete: bool                 # the footer was reached: the writer closed the file
    problem: str = ""              # why reading stopped early ("" when complete)
    bad_messages: int = 0          # messages whose JSON did not convert back (skipped, counted)
    unknown_topics: int = 0        # messages on topics that are not channels of this bus
    metadata: dict = dataclasses.field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        if not self.messages:
            return 0.0
        return (self.messages[-1][0] - self.messages[0][0]) / 1e9

    def summary(self) -> str:
        s = f"{self.path.name}: {len(self.messages)} messages over {self.duration_s:.1f} s"
        if not self.complete:
            s += f"; CUT SHORT ({self.problem}): everything before it plays"
        if self.bad_messages:
            s += f"; {self.bad_messages} messages unreadable, skipped"
        return s


def read_recording(path: Path, cfg=None) -> Recording:
    """Every readable message of an MCAP recording, in log-time order; never raises on a damaged file."""
    from mcap import records as R
    from mcap.stream_reader import StreamReader
    path = Path(path)
    by_name = {name: (key, t) for key, (name, t) in channel_types(cfg or load_config(None)).items()}
    rec = Recording(path, [], complete=False)
    std_topics = set(foxglove_std.topics())
    topics: dict[int, tuple] = {}
    try:
        with open(path, "rb") as f:
            for r in StreamReader(f, validate_crcs=True).records:
                if isinstance(r, R.Channel):
                    topics[r.id] = (r.topic, r.message_encoding)
                elif isinstance(r, R.Message):
                    topic, _enc = topics.get(r.channel_id, ("", ""))
                    raw = topic.endswith(UNDECODABLE_SUFFIX)
                    hit = by_name.get(topic[:-len(UNDECODABLE_SUFFIX)] if raw else topic)
                    if hit is None and topic in std_topics:
                        continue         # Foxglove's standard topics: derived from the LCM channels here
                    if hit is None:
                        rec.unknown_topics += 1
                        continue
                    try:
                        d = json.loads(r.data)
                        data = (base64.b64decode(d["data"], validate=True) if raw
                                else lcm_json.from_json(hit[1], d).encode())
                    except Exception:
                        rec.bad_messages += 1
                        continue
                    rec.messages.append((r.log_time, hit[0], data))
                elif isinstance(r, R.Metadata):
                    rec.metadata[r.name] = dict(r.metadata)
                elif isinstance(r, R.Footer):
                    rec.complete = True
    except Exception as e:   # EndOfFile inside a record, a bad CRC, garbage: stop here, keep what was read
        rec.problem = f"{type(e).__name__} after {len(rec.messages)} messages" + (f": {e}" if str(e) else "")
    if not rec.complete and not rec.problem:
        rec.problem = "no footer: the recorder did not close the file"
    rec.messages.sort(key=lambda m: m[0])
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pathformer.view.record", description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="the MCAP file to write")
    ap.add_argument("--duration-s", type=float, default=None, help="stop after this long (default: until SIGINT/SIGTERM)")
    ap.add_argument("--depth-max-hz", type=float, default=1.0)
    ap.add_argument("--lcm-url", default=None)
    a = ap.parse_args(argv)
    import lcm
    cfg = load_config(None)
    rec = Recorder(a.out, cfg, a.depth_max_hz)
    lc = lcm.LCM(a.lcm_url or cfg.lcm_url)
    for key, (name, _t) in rec.types.items():
        lc.subscribe(name, lambda _ch, data, key=key: rec.on_message(key, data)).set_queue_capacity(cfg.queue.length * 4)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    print(f"recording to {a.out}", flush=True)
    t_end = None if a.duration_s is None else time.monotonic() + a.duration_s
    while not stop and (t_end is None or time.monotonic() < t_end):
        lc.handle_timeout(50)
    rec.close()
    print(json.dumps({"out": str(a.out), "bytes": a.out.stat().st_size, "counts": rec.counts}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
