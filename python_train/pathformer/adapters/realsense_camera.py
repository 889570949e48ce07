"""pathformer-camera: an Intel RealSense depth camera -> depth_frame_t, through pyrealsense2.

  pathformer-camera [--serial S] [--config config/real_lite6.yaml] [--extrinsics F.yaml]
                    [--playback FILE.db3] [--record FILE.db3] [--frames N]

Publishes every depth frame with the intrinsics the device reports for that stream, the depth in
millimetres (z16 x the sensor's depth units), and T_base_camera from the calibration file
(pathformer_calibrate; the daemon's loader format, see extrinsics.py). With camera.color, the
colour stream aligned to depth (rs.align) goes into the same depth_frame_t (COLOR_RGB8).
--playback replays a recording (rosbag2 .db3, as librealsense 2.59 writes); --record also writes one.

Errors, each a message on stderr, a status_t (state error) and an exit code:
  no device / the serial not connected        exit 3
  a stream profile the device cannot give     exit 3 (e.g. a resolution over the bus's 1280x720 cap)
  an extrinsics file missing, malformed, or for another camera serial   exit 2
Dropped frames (frame-number gaps, waits over frame_timeout_ms) are counted, reported in the
status heartbeat and in --stats-out; the camera keeps going.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import sys
import time
from pathlib import Path

import numpy as np

from ..sim import lcm_types, messages
from ..sim.config import load_config
from . import extrinsics as extr_mod
from . import real_config

MAX_PIXELS = 1280 * 720            # depth_frame_t's frame cap (proto_lcm/depth_frame_t.lcm)
LOG_PREFIX = "pathformer-camera: "


class CameraError(RuntimeError):
    """A camera problem with a clear message; `code` is the process exit code."""

    def __init__(self, msg: str, code: int = 3):
        super().__init__(msg)
        self.code = code


def depth_to_mm(raw: np.ndarray, depth_units_m: float) -> np.ndarray:
    """z16 raw counts x depth units (m) -> uint16 millimetres (0 stays 0 = no return)."""
    if abs(depth_units_m - 0.001) < 1e-9:
        return raw.astype("<u2", copy=False)
    mm = np.rint(raw.astype(np.float64) * (depth_units_m * 1000.0))
    return np.clip(mm, 0, 65535).astype("<u2")


class FrameConverter:
    """rs.depth_frame (+ aligned rs.video_frame) -> depth_frame_t, counting dropped frames."""

    def __init__(self, extr: extr_mod.Extrinsics, depth_units_m: float, color: bool = True):
        self.t = lcm_types.load()
        self.extr = extr
        self.depth_units_m = depth_units_m
        self.color = color
        self.last_number: int | None = None
        self.dropped = 0
        self.converted = 0
        self.color_mismatch = 0
        self.warned_distortion = False

    def convert(self, depth, color=None):
        import pyrealsense2 as rs
        vp = depth.get_profile().as_video_stream_profile()
        if vp.format() != rs.format.z16:
            raise CameraError(f"depth stream format {vp.format()} is not z16")
        intr = vp.get_intrinsics()
        w, h = depth.get_width(), depth.get_height()
        if w * h > MAX_PIXELS or w < 1 or h < 1:
            raise CameraError(f"depth stream {w}x{h} is over the bus's {MAX_PIXELS}-pixel frame cap")
        if any(abs(c) > 1e-6 for c in intr.coeffs) and not self.warned_distortion:
            self.warned_distortion = True
            print(f"{LOG_PREFIX}warning: depth intrinsics have distortion {list(intr.coeffs)} "
                  "(depth_frame_t is pinhole)", file=sys.stderr, flush=True)
        n = depth.get_frame_number()
        if self.last_number is not None and n > self.last_number + 1:
            self.dropped += n - self.last_number - 1
        self.last_number = n
        raw = np.asanyarray(depth.get_data()).reshape(h, w)
        mm = depth_to_mm(raw, self.depth_units_m)
        rgb = None
        # Colour only when aligned to this depth image (same size: rs.align made it so, or the
        # device gives it so); anything else goes out depth-only (COLOR_NONE), counted.
        if self.color and color is not None:
            if color.get_width() == w and color.get_height() == h and \
                    color.get_profile().format() == rs.format.rgb8:
                rgb = np.asanyarray(color.get_data()).reshape(h, w, 3)
            else:
                self.color_mismatch += 1
        m = messages.depth_frame(mm, intr.fx, intr.fy, intr.ppx, intr.ppy, self.extr.T_base_camera,
                                 self.extr.quaternion_xyzw, utime=int(time.time() * 1e6), color_rgb8=rgb)
        self.converted += 1
        return m


@dataclasses.dataclass
class Source:
    """Where framesets come from: wait(timeout_ms) -> frameset (raises RuntimeError on timeout)."""
    wait: object
    depth_units_m: float
    serial: str
    stop: object
    aligned: bool


def open_pipeline(cam: real_config.CameraConfig, serial: str, playback: str | None, record: str | None) -> Source:
    import pyrealsense2 as rs
    ctx = rs.context()
    pipe = rs.pipeline(ctx)
    config = rs.config()
    if playback:
        if not Path(playback).exists():
            raise CameraError(f"playback file {playback} does not exist", code=2)
        config.enable_device_from_file(playback, repeat_playback=False)
    else:
        devices = list(ctx.query_devices())
        if not devices:
            raise CameraError("no RealSense device connected (check the USB 3 cable and `rs-enumerate-devices`)")
        serials = [d.get_info(rs.camera_info.serial_number) for d in devices]
        if serial and serial not in serials:
            raise CameraError(f"RealSense {serial} is not connected (connected: {serials})")
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.depth, cam.width, cam.height, rs.format.z16, cam.fps)
        if cam.color:
            config.enable_stream(rs.stream.color, cam.width, cam.height, rs.format.rgb8, cam.fps)
        if record:
            config.enable_record_to_file(record)
    try:
        profile = pipe.start(config)
    except RuntimeError as e:
        text = str(e)
        if "No device connected" in text:
            raise CameraError("no RealSense device connected (pipeline.start: No device connected)") from e
        raise CameraError(f"the device cannot give the stream profile {cam.width}x{cam.height} z16 @ {cam.fps} Hz"
                          f"{' + rgb8' if cam.color else ''}: {text}") from e
    dev = profile.get_device()
    if playback:
        dev.as_playback().set_real_time(False)
    sensor = dev.first_depth_sensor()
    units = float(sensor.get_depth_scale())
    dev_serial = dev.get_info(rs.camera_info.serial_number) if dev.supports(rs.camera_info.serial_number) else ""
    has_color = any(s.stream_type() == rs.stream.color for s in profile.get_streams())
    align = rs.align(rs.stream.depth) if has_color and cam.color else None

    def wait(timeout_ms):
        fs = pipe.wait_for_frames(int(timeout_ms))
        return align.process(fs) if align is not None else fs
    return Source(wait, units, dev_serial, pipe.stop, align is not None)


class CameraNode:
    def __init__(self, source: Source, extr: extr_mod.Extrinsics, lcm_cfg, cam: real_config.CameraConfig, url=None,
                 lc=None):
        import lcm
        self.source = source
        self.cfg = lcm_cfg
        self.cam = cam
        self.lc = lc if lc is not None else lcm.LCM(url or lcm_cfg.lcm_url)
        self.conv = FrameConverter(extr, source.depth_units_m, cam.color)
        self.timeouts = 0
        self.errors = 0
        self.stop = False

    def status(self, state: int, log: str, error: str = "") -> None:
        t = lcm_types.load()
        m = t.status_t()
        m.utime, m.state, m.request_id, m.result = messages.now_utime(), state, 0, 0
        m.error_message, m.log = error[:1000], (LOG_PREFIX + log)[:1000]
        self.lc.publish(self.cfg.channels.status, m.encode())

    def run(self, max_frames: int | None = None, end_on_timeout: bool = False) -> int:
        next_status = 0.0
        while not self.stop and (max_frames is None or self.conv.converted < max_frames):
            try:
                fs = self.source.wait(self.cam.frame_timeout_ms)
            except RuntimeError as e:
                self.timeouts += 1
                if end_on_timeout:
                    break
                self.status(5, "no frame", f"no frame within {self.cam.frame_timeout_ms:.0f} ms ({e})")
                continue
            depth = fs.get_depth_frame()
            if not depth:
                self.conv.dropped += 1
                continue
            color = fs.get_color_frame() if self.source.aligned else None
            m = self.conv.convert(depth, color if color else None)
            self.lc.publish(self.cfg.channels.depth_frame, m.encode())
            now = time.monotonic()
            if now >= next_status:
                next_status = now + 1.0
                self.status(0, f"streaming: {self.conv.converted} frames, {self.conv.dropped} dropped, "
                               f"{self.timeouts} timeouts")
        return 0

    def stats(self) -> dict:
        return {"frames": self.conv.converted, "dropped": self.conv.dropped, "timeouts": self.timeouts,
                "color_mismatch": self.conv.color_mismatch,
                "depth_units_m": self.source.depth_units_m, "serial": self.source.serial}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pathformer-camera", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--serial", help="device serial (default: camera.serial of the config, else the only device)")
    ap.add_argument("--config", help="real cell config (default: config/real_lite6.yaml)")
    ap.add_argument("--extrinsics", help="T_base_camera YAML (default: camera.extrinsics of the config)")
    ap.add_argument("--playback", help="replay a recording (.db3) instead of a device")
    ap.add_argument("--record", help="also record the device's streams to this .db3")
    ap.add_argument("--frames", type=int, help="exit after this many frames")
    ap.add_argument("--lcm-url", help="override the bus URL")
    ap.add_argument("--stats-out", help="write frame counters (JSON) here on exit")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cfg = real_config.load(args.config)
        lcm_cfg = load_config(cfg.lcm_channels or None)
        lcm_types.load()
        path = args.extrinsics or cfg.camera.extrinsics
        if not path:
            raise CameraError("no extrinsics file (camera.extrinsics or --extrinsics): run pathformer_calibrate", 2)
        if not Path(path).is_absolute() and not Path(path).exists():
            path = str(real_config.REPO_ROOT / path)
        extr = extr_mod.load(path)
    except (ValueError, RuntimeError) as e:
        print(f"{LOG_PREFIX}{e}", file=sys.stderr)
        return getattr(e, "code", 2)
    cam = cfg.camera
    node = None
    try:
        src = open_pipeline(cam, args.serial or cam.serial, args.playback, args.record)
        if extr.camera_serial and src.serial and extr.camera_serial != src.serial:
            src.stop()
            raise CameraError(f"extrinsics {path} are for camera {extr.camera_serial}, this is {src.serial}", 2)
        node = CameraNode(src, extr, lcm_cfg, cam, url=args.lcm_url)

        def on_signal(signum, frame):
            node.stop = True
        signal.signal(signal.SIGTERM, on_signal)
        signal.signal(signal.SIGINT, on_signal)
        node.run(args.frames, end_on_timeout=bool(args.playback))
        src.stop()
    except CameraError as e:
        print(f"{LOG_PREFIX}{e}", file=sys.stderr)
        try:
            import lcm
            t = lcm_types.load()
            m = t.status_t()
            m.utime, m.state, m.request_id, m.result = messages.now_utime(), 5, 0, 0
            m.error_message, m.log = str(e)[:1000], LOG_PREFIX + "error"
            lcm.LCM(args.lcm_url or lcm_cfg.lcm_url).publish(lcm_cfg.channels.status, m.encode())
        except Exception:
            pass
        return e.code
    finally:
        if node is not None and args.stats_out:
            Path(args.stats_out).write_text(json.dumps(node.stats(), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
