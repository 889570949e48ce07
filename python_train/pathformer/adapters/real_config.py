"""Loader of the real cell's configuration (config/real_lite6.yaml): the xArm adapter, the camera and
the limits. The bus itself (URL, channels, rates, watchdog) stays in config/lcm_channels.yaml, named
here by path, so there is one definition of it. Every key is optional (defaults below); an unknown
key or a bad value is an error, so a typo never falls back silently.

Units are in the names: *_ms milliseconds, *_rad radians, *_m metres, *_hz hertz.
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_PATH = REPO_ROOT / "config" / "real_lite6.yaml"


@dataclasses.dataclass(frozen=True)
class AdapterConfig:
    """pathformer-xarm. Invariants: 0 < speed_scale <= 1; fence lower < upper per axis."""
    report: str = "real"                  # real (30003, 100 Hz) | normal (30001) | rich (30002)
    min_firmware: tuple = (2, 0, 0)       # controller firmware at least this (major, minor, revision)
    speed_scale: float = 0.25             # of the URDF velocity limits: the fastest command accepted
    limit_margin_rad: float = 0.0087      # commands stay this far inside the URDF joint limits (0.5 deg)
    max_lead_rad: float = 0.25            # a command this far from the measured position is refused
    start_lead_rad: float = 0.05          # ... the first of a stream (or after a pause) this far
    max_command_age_ms: float = 250.0     # a command whose utime is older than this is stale
    max_command_lead_ms: float = 500.0    # ... or further in the future than this
    servo_block_ms: float = 100.0         # a servo_j in flight this long: stop the controller
    rearm_silence_ms: float = 200.0       # after a stop, the command stream must pause this long
    reconnect_initial_s: float = 0.2      # reconnect back-off: first wait, doubled up to the max
    reconnect_max_s: float = 5.0
    error_poll_hz: float = 5.0            # get_err_warn_code while idle (the real report has no codes)
    nice: int = 0                         # < 0: ask for a higher CPU priority (needs CAP_SYS_NICE); a report
                                          # read late hides a stall from the freshness timer
    estop_rt_priority: int = 20           # SCHED_FIFO priority of the e-stop thread (1-99; 0 = normal
                                          # scheduling): it only waits on the bus and sends set_state(4)
    # Workspace fence (base frame, metres): a command whose TCP leaves this box is refused.
    fence_lower_m: tuple = (-0.45, -0.45, -0.005)
    fence_upper_m: tuple = (0.45, 0.45, 0.45)


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """pathformer-camera."""
    serial: str = ""                      # "" = the only connected device
    width: int = 640
    height: int = 480
    fps: int = 15
    color: bool = True                    # colour aligned to depth, when the bus type carries it
    extrinsics: str = ""                  # T_base_camera YAML (pathformer_calibrate); "" = required on the CLI
    frame_timeout_ms: float = 1000.0      # no frame for this long: error status, counted as dropped


@dataclasses.dataclass(frozen=True)
class RealConfig:
    lcm_channels: str = ""                # "" = config/lcm_channels.yaml (or $PATHFORMER_LCM_CONFIG)
    adapter: AdapterConfig = AdapterConfig()
    camera: CameraConfig = CameraConfig()


def _coerce(name: str, default, value):
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{name}: expected true or false")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ValueError(f"{name}: expected a string")
        return value
    if isinstance(default, int):
        if name.endswith(".nice"):
            if isinstance(value, bool) or not isinstance(value, int) or not -20 <= value <= 19:
                raise ValueError(f"{name}: expected an integer in [-20, 19]")
            return value
        if name.endswith(".estop_rt_priority"):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 99:
                raise ValueError(f"{name}: expected an integer in [0, 99]")
            return value
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: expected an integer >= 1")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name}: expected a finite number > 0")
        return float(value)
    if isinstance(default, tuple):
        if not isinstance(value, list) or len(value) != len(default) or \
                not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
            raise ValueError(f"{name}: expected a list of {len(default)} finite numbers")
        return tuple(type(d)(v) if isinstance(d, int) else float(v) for d, v in zip(default, value))
    raise TypeError(name)


def _section(cls, raw, where: str):
    if raw is None:
        return cls()
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping")
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - fields)
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown} (known: {sorted(fields)})")
    d = cls()
    return cls(**{k: _coerce(f"{where}.{k}", getattr(d, k), v) for k, v in raw.items()})


def validate(cfg: RealConfig) -> RealConfig:
    a = cfg.adapter
    if a.report not in ("real", "normal", "rich"):
        raise ValueError(f"adapter.report: {a.report!r} is not real | normal | rich")
    if not 0 < a.speed_scale <= 1:
        raise ValueError("adapter.speed_scale must be in (0, 1]")
    if any(lo >= hi for lo, hi in zip(a.fence_lower_m, a.fence_upper_m)):
        raise ValueError("adapter.fence_lower_m must be below fence_upper_m on every axis")
    return cfg


def load(path: str | os.PathLike | None = None) -> RealConfig:
    """`path`, else config/real_lite6.yaml when it exists, else the defaults."""
    p = Path(path) if path else DEFAULT_PATH
    if not p.exists():
        if path:
            raise ValueError(f"cannot read {p}: no such file")
        return RealConfig()
    try:
        raw = yaml.safe_load(p.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ValueError(f"{p}: {e}") from e
    if not isinstance(raw, dict):
        raise ValueError(f"{p}: expected a mapping at the top level")
    known = {"lcm_channels", "adapter", "camera"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ValueError(f"{p}: unknown keys {unknown} (known: {sorted(known)})")
    ch = raw.get("lcm_channels", "")
    if not isinstance(ch, str):
        raise ValueError(f"{p}: lcm_channels must be a path string")
    if ch and not os.path.isabs(ch):
        ch = str((REPO_ROOT / ch) if not (p.parent / ch).exists() else (p.parent / ch))
    try:
        return validate(RealConfig(ch, _section(AdapterConfig, raw.get("adapter"), "adapter"),
                                   _section(CameraConfig, raw.get("camera"), "camera")))
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from e
