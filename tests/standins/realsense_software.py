"""A RealSense that exists only in librealsense: rs.software_device with a Z16 depth stream (and
optionally RGB8 colour) whose frames the tests inject, read back through the real SDK (syncer).
Also writes a recording (.db3, rosbag2, as librealsense 2.59 records) of injected frames.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pyrealsense2 as rs

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python_train"))

from pathformer.adapters.realsense_camera import Source  # noqa: E402


class SoftwareCamera:
    def __init__(self, width, height, fx, fy, cx, cy, depth_units_m=0.001, fps=30, serial="000000000001",
                 color=False):
        self.w, self.h = width, height
        self.dev = rs.software_device()
        self.dev.register_info(rs.camera_info.serial_number, serial)
        self.dev.register_info(rs.camera_info.name, "PathFormer software RealSense")
        self.sensor = self.dev.add_sensor("Stereo Module")
        intr = rs.intrinsics()
        intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = width, height, fx, fy, cx, cy
        intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid, vs.width, vs.height, vs.fps = rs.stream.depth, 0, 0, width, height, fps
        vs.bpp, vs.fmt, vs.intrinsics = 2, rs.format.z16, intr
        self.depth_profile = self.sensor.add_video_stream(vs)
        self.sensor.add_read_only_option(rs.option.depth_units, depth_units_m)
        self.color_profile = None
        self.color_sensor = None
        if color:
            cs = rs.video_stream()
            cs.type, cs.index, cs.uid, cs.width, cs.height, cs.fps = rs.stream.color, 0, 1, width, height, fps
            cs.bpp, cs.fmt, cs.intrinsics = 3, rs.format.rgb8, intr
            self.color_sensor = self.dev.add_sensor("RGB Camera")
            self.color_profile = self.color_sensor.add_video_stream(cs)
        self.dev.create_matcher(rs.matchers.default)
        self.units = depth_units_m
        self.serial = serial
        self.number = 0

    def start(self, recorder_path: str | None = None) -> Source:
        self.syncer = rs.syncer()
        profiles = [self.depth_profile] + ([self.color_profile] if self.color_profile else [])
        self.reading = self.sensor
        if recorder_path:
            # Frames are recorded only when they pass through the recorder's own sensor.
            self.recorder = rs.recorder(recorder_path, self.dev)
            self.reading = self.recorder.query_sensors()[0]
        self.reading.open(profiles[:1])
        self.reading.start(self.syncer)
        if self.color_profile is not None:
            # Colour to a queue of its own: librealsense's syncer pairs a software device's two
            # sensors only now and then, and the tests want every frame.
            self.color_queue = rs.frame_queue(8, keep_frames=True)
            self.color_sensor.open(self.color_profile)
            self.color_sensor.start(self.color_queue)
        return Source(lambda timeout_ms: self.syncer.wait_for_frames(int(timeout_ms)), self.units, self.serial,
                      self.stop, False)

    def inject(self, depth_raw: np.ndarray, number: int | None = None, rgb: np.ndarray | None = None) -> None:
        self.number = self.number + 1 if number is None else number
        ts = time.time() * 1000.0
        f = rs.software_video_frame()
        f.pixels = np.ascontiguousarray(depth_raw, dtype="<u2").tobytes()
        f.stride, f.bpp = self.w * 2, 2
        f.timestamp, f.domain, f.frame_number = ts, rs.timestamp_domain.hardware_clock, self.number
        f.profile = self.depth_profile.as_video_stream_profile()
        self.sensor.on_video_frame(f)
        if rgb is not None and self.color_profile is not None:
            c = rs.software_video_frame()
            c.pixels = np.ascontiguousarray(rgb, dtype=np.uint8).tobytes()
            c.stride, c.bpp = self.w * 3, 3
            c.timestamp, c.domain, c.frame_number = ts, rs.timestamp_domain.hardware_clock, self.number
            c.profile = self.color_profile.as_video_stream_profile()
            self.color_sensor.on_video_frame(c)

    def stop(self) -> None:
        try:
            if self.color_profile is not None:
                self.color_sensor.stop()
                self.color_sensor.close()
            self.reading.stop()
            self.reading.close()
        except RuntimeError:
            pass
        if getattr(self, "recorder", None) is not None:
            self.recorder.pause()
            self.recorder = None
