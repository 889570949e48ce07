"""Loader of config/lcm_channels.yaml: the one definition of the LCM URL, channels (each with the LCM
type it carries), rates, watchdog, queue length and authentication (the C++ daemon reads the same
file). Missing keys take the defaults below, which equal the file's; unknown keys and bad values are
errors, so a typo cannot silently fall back.

A channel is `key: {name: LCM_CHANNEL, type: some_t}` (type = a struct of proto_lcm/, package
pathformer_lcm) or, in an override file, `key: LCM_CHANNEL` (the type stays the default's).
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_CONFIG_PATH = REPO_ROOT / "config" / "lcm_channels.yaml"


@dataclasses.dataclass(frozen=True)
class Channels:
    depth_frame: str = "PATHFORMER_DEPTH"
    joint_state: str = "PATHFORMER_JOINT_STATE"
    joint_command: str = "PATHFORMER_JOINT_COMMAND"
    task_request: str = "PATHFORMER_TASK_REQUEST"
    detections: str = "PATHFORMER_DETECTIONS"
    perceived: str = "PATHFORMER_PERCEIVED"
    plan: str = "PATHFORMER_PLAN"
    status: str = "PATHFORMER_STATUS"
    estop: str = "PATHFORMER_ESTOP"


@dataclasses.dataclass(frozen=True)
class ChannelTypes:
    """The LCM type each channel carries (channels.<key>.type). These are the types the Python
    codecs (pathformer.sim.messages, the twin, the adapters) speak on each channel, as the C++
    codecs are compiled against theirs: both loaders refuse a file that names another type, so the
    file states the wire contract and every reader of it (the view, the recorder) can trust it."""
    depth_frame: str = "depth_frame_t"
    joint_state: str = "joint_state_t"
    joint_command: str = "joint_command_t"
    task_request: str = "task_request_t"
    detections: str = "detections_t"
    perceived: str = "detections_t"
    plan: str = "plan_t"
    status: str = "status_t"
    estop: str = "estop_t"


@dataclasses.dataclass(frozen=True)
class Rates:
    servo_hz: float = 100.0
    joint_state_hz: float = 200.0
    depth_hz: float = 10.0
    detections_hz: float = 10.0
    status_hz: float = 2.0


@dataclasses.dataclass(frozen=True)
class Watchdog:
    joint_state_timeout_ms: float = 100.0
    command_timeout_ms: float = 100.0


@dataclasses.dataclass(frozen=True)
class Queue:
    length: int = 512


@dataclasses.dataclass(frozen=True)
class Auth:
    window_ms: float = 2000.0
    key_dir: str = ""
    command_senders: tuple = ("cmd", "test")
    servo_senders: tuple = ("daemon",)
    daemon_key: str = "daemon"


@dataclasses.dataclass(frozen=True)
class LcmConfig:
    lcm_url: str = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
    channels: Channels = Channels()
    rates: Rates = Rates()
    watchdog: Watchdog = Watchdog()
    queue: Queue = Queue()
    auth: Auth = Auth()
    types: ChannelTypes = ChannelTypes()

    def channel_types(self) -> dict[str, tuple[str, str]]:
        """{config key: (LCM channel name, LCM type name)} of every channel, in the file's order."""
        return {f.name: (getattr(self.channels, f.name), getattr(self.types, f.name))
                for f in dataclasses.fields(Channels)}

    def to_dict(self) -> dict:
        """The file's layout (load_config of its YAML gives this config back)."""
        d = dataclasses.asdict(self)
        del d["types"]
        d["channels"] = {k: {"name": n, "type": t} for k, (n, t) in self.channel_types().items()}
        d["auth"] = {k: list(v) if isinstance(v, tuple) else v for k, v in d["auth"].items()}
        return d

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _section(cls, raw, where: str):
    if raw is None:
        return cls()
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(raw).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - set(fields))
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown} (known: {sorted(fields)})")
    values = {}
    for name, value in raw.items():
        default = getattr(cls(), name)
        key = f"{where}.{name}"
        if isinstance(default, tuple):
            if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
                raise ValueError(f"{key}: expected a non-empty list of key ids")
            value = tuple(value)
        elif isinstance(default, str):
            if not isinstance(value, str) or (not value.strip() and name != "key_dir"):
                raise ValueError(f"{key}: expected a non-empty string")
        elif isinstance(default, bool) or isinstance(value, bool):
            raise ValueError(f"{key}: expected a number")
        elif isinstance(default, int):
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{key}: expected an integer >= 1")
        else:
            if not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"{key}: expected a number > 0")
            value = float(value)
        values[name] = value
    return cls(**values)


def _lcm_type_names() -> set[str]:
    from .lcm_types import lcm_files
    return {f.stem for f in lcm_files()}


def _channels(raw, where: str) -> tuple[Channels, ChannelTypes]:
    """channels: each key a channel name (string) or {name, type}; see the module comment."""
    if raw is None:
        return Channels(), ChannelTypes()
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(raw).__name__}")
    names, types = {}, {}
    for key, value in raw.items():
        if isinstance(value, dict):
            unknown = sorted(set(value) - {"name", "type"})
            if unknown:
                raise ValueError(f"{where}.{key}: unknown keys {unknown} (known: ['name', 'type'])")
            if "name" in value:
                names[key] = value["name"]
            if "type" in value:
                t = value["type"]
                if not isinstance(t, str) or not t.strip():
                    raise ValueError(f"{where}.{key}.type: expected an LCM type name")
                known = _lcm_type_names()
                if t not in known:
                    raise ValueError(f"{where}.{key}.type: no LCM type {t!r} in proto_lcm/ (known: {sorted(known)})")
                spoken = getattr(ChannelTypes(), key, None)
                if spoken is not None and t != spoken:
                    raise ValueError(f"{where}.{key}.type: {t!r}, but the Python codecs carry {spoken!r} on it")
                types[key] = t
        else:
            names[key] = value
    ch = _section(Channels, names, where)      # unknown keys and bad names are refused here
    return ch, ChannelTypes(**types)


def load_config(path: str | os.PathLike | None = None) -> LcmConfig:
    """Reads the channel config: `path`, else $PATHFORMER_LCM_CONFIG, else config/lcm_channels.yaml."""
    p = Path(path or os.environ.get("PATHFORMER_LCM_CONFIG") or DEFAULT_CONFIG_PATH)
    try:
        raw = yaml.safe_load(p.read_text())
    except OSError as e:
        raise ValueError(f"cannot read LCM config {p}: {e}") from e
    except yaml.YAMLError as e:
        raise ValueError(f"LCM config {p} is not valid YAML: {e}") from e
    raw = raw or {}
    if not isinstance(raw, dict):
        raise ValueError(f"LCM config {p}: expected a mapping at the top level")
    known = {"lcm_url", "channels", "rates", "watchdog", "queue", "auth"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ValueError(f"LCM config {p}: unknown keys {unknown} (known: {sorted(known)})")
    url = raw.get("lcm_url", LcmConfig.lcm_url)
    if not isinstance(url, str) or "://" not in url:
        raise ValueError(f"LCM config {p}: lcm_url must look like provider://address, got {url!r}")
    channels, types = _channels(raw.get("channels"), "channels")
    cfg = LcmConfig(url, channels, _section(Rates, raw.get("rates"), "rates"),
                    _section(Watchdog, raw.get("watchdog"), "watchdog"), _section(Queue, raw.get("queue"), "queue"),
                    _section(Auth, raw.get("auth"), "auth"), types)
    names = list(dataclasses.asdict(cfg.channels).values())
    if len(set(names)) != len(names):
        raise ValueError(f"LCM config {p}: two messages share a channel name")
    return cfg
