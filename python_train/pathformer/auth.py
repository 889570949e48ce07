"""Authenticated commands on the LCM bus: keys, signing and verification (docs/security.md).

Every message that can cause motion or lift a stop (task_request_t, joint_command_t, an e-stop
clear) carries `auth` (proto_lcm/auth_t.lcm): key_id, counter, utime and
tag = HMAC-SHA256(secret, DOMAIN 0x00 channel 0x00 encoding-with-zero-tag). The C++ runtime
(pathformer/security/*.h) computes the same bytes; tests/python/test_auth.py checks both ways.

Keys: one file per key id, <key dir>/<key_id>.key, owned by the user and readable by nobody else
(mode 0600 or stricter; group / world permission bits -> refused), holding exactly three lines:

    pathformer-hmac-sha256-v1
    key_id <key_id>
    secret <64 lowercase hex digits = 32 random bytes>

Key dir: $PATHFORMER_KEYS, else $PATHFORMER_CACHE/keys, else ~/.cache/pathformer/keys (mode 0700).

    python -m pathformer.auth ensure cmd daemon test    # create the missing keys
    python -m pathformer.auth rotate cmd                # a new secret for an existing key id
    python -m pathformer.auth show                      # key ids, paths, modes (never secrets)

Receivers: Verifier(keys).verify(msg, channel) returns the sender's key id or raises
AuthRejected(reason) with reason one of REASONS; it counts every outcome in `counts`.
Replay state (the last accepted counter per key) lives in the Verifier, not in the transport.
"""
from __future__ import annotations

import argparse
import collections
import dataclasses
import hashlib
import hmac
import os
import re
import secrets
import stat
import sys
import time
from pathlib import Path
from typing import Callable, Iterable

DOMAIN = b"pathformer-auth-v1"
HEADER = "pathformer-hmac-sha256-v1"
TAG_BYTES = 32
SECRET_BYTES = 32
KEY_ID_RE = re.compile(r"[A-Za-z0-9_.-]{1,64}")
DEFAULT_WINDOW_US = 2_000_000
MAX_KEY_FILE_BYTES = 4096
ZERO_TAG = bytes(TAG_BYTES)
# Stable rejection reasons (counters, status lines, the security table).
REASONS = ("unauthenticated", "unknown_key", "bad_tag", "stale", "replayed")


class KeyFileError(ValueError):
    """A key file is missing, malformed or readable by others: the process must refuse to start."""


class AuthRejected(ValueError):
    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


def now_utime() -> int:
    return time.time_ns() // 1000


def key_dir(directory: str | os.PathLike | None = None) -> Path:
    if directory:
        return Path(directory)
    if os.environ.get("PATHFORMER_KEYS"):
        return Path(os.environ["PATHFORMER_KEYS"])
    if os.environ.get("PATHFORMER_CACHE"):
        return Path(os.environ["PATHFORMER_CACHE"]) / "keys"
    return Path.home() / ".cache" / "pathformer" / "keys"


def key_path(key_id: str, directory: str | os.PathLike | None = None) -> Path:
    check_key_id(key_id)
    return key_dir(directory) / f"{key_id}.key"


def check_key_id(key_id: str) -> str:
    if not isinstance(key_id, str) or not KEY_ID_RE.fullmatch(key_id):
        raise KeyFileError(f"bad key id {key_id!r} (expected [A-Za-z0-9_.-]{{1,64}})")
    return key_id


@dataclasses.dataclass(frozen=True)
class Key:
    key_id: str
    secret: bytes = dataclasses.field(repr=False)

    def __post_init__(self):
        check_key_id(self.key_id)
        if len(self.secret) != SECRET_BYTES:
            raise KeyFileError(f"key {self.key_id}: secret must be {SECRET_BYTES} bytes")


def parse_key(text: str, where: str = "key") -> Key:
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if len(lines) != 3 or lines[0] != HEADER:
        raise KeyFileError(f"{where}: malformed (expected '{HEADER}', 'key_id ID', 'secret HEX')")
    kid = lines[1].split(" ")
    sec = lines[2].split(" ")
    if len(kid) != 2 or kid[0] != "key_id" or len(sec) != 2 or sec[0] != "secret":
        raise KeyFileError(f"{where}: malformed key_id / secret line")
    if not re.fullmatch(r"[0-9a-f]{%d}" % (2 * SECRET_BYTES), sec[1]):
        raise KeyFileError(f"{where}: secret must be {2 * SECRET_BYTES} lowercase hex digits")
    return Key(check_key_id(kid[1]), bytes.fromhex(sec[1]))


def format_key(key: Key) -> str:
    return f"{HEADER}\nkey_id {key.key_id}\nsecret {key.secret.hex()}\n"


def load_key(path: str | os.PathLike) -> Key:
    """Reads a key file; refuses a missing, non-regular, foreign-owned, group/world-accessible or
    malformed one (KeyFileError, naming the path and the fix)."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        raise KeyFileError(f"key file {p} is missing (create it: pathformer_keys ensure {p.stem})") from None
    except OSError as e:
        raise KeyFileError(f"key file {p}: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {p} is not a regular file")
        if st.st_uid != os.geteuid():
            raise KeyFileError(f"key file {p} belongs to uid {st.st_uid}, not to this user")
        if st.st_mode & 0o077:
            raise KeyFileError(f"key file {p} has mode {stat.S_IMODE(st.st_mode):04o}: readable by group or "
                               f"others; refusing it (chmod 600 {p}, then rotate the key)")
        data = os.read(fd, MAX_KEY_FILE_BYTES + 1)
    finally:
        os.close(fd)
    if len(data) > MAX_KEY_FILE_BYTES:
        raise KeyFileError(f"key file {p} is too large")
    try:
        key = parse_key(data.decode("ascii"), str(p))
    except UnicodeDecodeError:
        raise KeyFileError(f"key file {p}: not ASCII") from None
    if key.key_id != p.stem:
        raise KeyFileError(f"key file {p} holds key id {key.key_id!r}, not {p.stem!r}")
    return key


def load_key_id(key_id: str, directory: str | os.PathLike | None = None) -> Key:
    return load_key(key_path(key_id, directory))


def _write_key(key: Key, directory: str | os.PathLike | None) -> Path:
    d = key_dir(directory)
    d.mkdir(mode=0o700, parents=True, exist_ok=True)
    p = d / f"{key.key_id}.key"
    tmp = d / f".{key.key_id}.key.{os.getpid()}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.write(fd, format_key(key).encode("ascii"))
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, p)   # atomic: a reader sees the old key or the new one, never half of one
    return p


def create_key(key_id: str, directory: str | os.PathLike | None = None) -> Path:
    """A new random key (secrets.token_bytes); refuses to overwrite (use rotate_key)."""
    p = key_path(key_id, directory)
    if p.exists():
        raise KeyFileError(f"key file {p} exists (rotate it instead)")
    return _write_key(Key(key_id, secrets.token_bytes(SECRET_BYTES)), directory)


def rotate_key(key_id: str, directory: str | os.PathLike | None = None) -> Path:
    """Replaces the secret of an existing key id (receivers load keys at start: restart them)."""
    load_key_id(key_id, directory)  # must exist and be sound
    return _write_key(Key(key_id, secrets.token_bytes(SECRET_BYTES)), directory)


def ensure_keys(key_ids: Iterable[str], directory: str | os.PathLike | None = None) -> list[Path]:
    """Creates the missing keys; checks the existing ones (a bad one raises). Returns created paths."""
    created = []
    for kid in key_ids:
        p = key_path(kid, directory)
        if p.exists():
            load_key(p)
        else:
            created.append(create_key(kid, directory))
    return created


def compute_tag(secret: bytes, channel: str, encoding_zero_tag: bytes) -> bytes:
    """HMAC-SHA256 over DOMAIN 0x00 channel 0x00 encoding (the message encoded with a zero tag)."""
    h = hmac.new(secret, DOMAIN + b"\0" + channel.encode("utf-8") + b"\0", hashlib.sha256)
    h.update(encoding_zero_tag)
    return h.digest()


def unsigned(msg):
    """Fills msg.auth as 'not signed' (key_id "", zero tag) so the message encodes; returns msg."""
    a = msg.auth
    a.key_id, a.counter, a.utime, a.tag = "", 0, 0, ZERO_TAG
    return msg


class Signer:
    """Signs messages with one key. Counter: max(previous + 1, utime), so it also grows across
    restarts of the sender and across short-lived processes sharing a key (pathformer_cmd)."""

    def __init__(self, key: Key, clock: Callable[[], int] = now_utime):
        self.key = key
        self.clock = clock
        self.counter = 0

    @classmethod
    def from_key_id(cls, key_id: str, directory: str | os.PathLike | None = None) -> "Signer":
        return cls(load_key_id(key_id, directory))

    def sign(self, msg, channel: str) -> bytes:
        """Fills msg.auth and returns the encoded, signed message."""
        now = int(self.clock())
        self.counter = max(self.counter + 1, now)
        a = msg.auth
        a.key_id, a.counter, a.utime, a.tag = self.key.key_id, self.counter, now, ZERO_TAG
        a.tag = compute_tag(self.key.secret, channel, msg.encode())
        return msg.encode()


class Verifier:
    """Checks auth of decoded messages against a set of trusted keys.

    Order: unsigned -> unknown key -> tag -> time window -> counter; the replay state (last
    accepted counter per key id) advances only for a message that passed everything.
    """

    def __init__(self, keys: Iterable[Key], window_us: int = DEFAULT_WINDOW_US,
                 clock: Callable[[], int] = now_utime):
        self.keys = {k.key_id: k for k in keys}
        self.window_us = int(window_us)
        self.clock = clock
        self.last_counter: dict[str, int] = {}
        self.counts: collections.Counter = collections.Counter()

    @classmethod
    def from_key_ids(cls, key_ids: Iterable[str], directory: str | os.PathLike | None = None,
                     window_us: int = DEFAULT_WINDOW_US) -> "Verifier":
        return cls([load_key_id(k, directory) for k in key_ids], window_us)

    def _reject(self, reason: str, detail: str = ""):
        self.counts[reason] += 1
        raise AuthRejected(reason, detail)

    def verify(self, msg, channel: str, now: int | None = None) -> str:
        a = msg.auth
        if not a.key_id:
            self._reject("unauthenticated")
        key = self.keys.get(a.key_id)
        if key is None:
            self._reject("unknown_key", a.key_id[:64])
        tag = bytes(a.tag)
        if len(tag) != TAG_BYTES:
            self._reject("bad_tag", f"tag of {len(tag)} bytes")
        a.tag = ZERO_TAG
        try:
            expected = compute_tag(key.secret, channel, msg.encode())
        finally:
            a.tag = tag
        if not hmac.compare_digest(tag, expected):
            self._reject("bad_tag", a.key_id)
        now = int(self.clock() if now is None else now)
        if abs(a.utime - now) > self.window_us:
            self._reject("stale", f"{(now - a.utime) / 1e6:.3f} s off")
        if a.counter <= self.last_counter.get(a.key_id, -1):
            self._reject("replayed", f"counter {a.counter} <= {self.last_counter[a.key_id]}")
        self.last_counter[a.key_id] = a.counter
        self.counts["accepted"] += 1
        return a.key_id

    def summary(self) -> dict:
        return {"accepted": self.counts.get("accepted", 0),
                "rejected": {r: self.counts.get(r, 0) for r in REASONS},
                "rejected_total": sum(self.counts.get(r, 0) for r in REASONS)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="pathformer keys", description="create, rotate and list bus keys")
    ap.add_argument("--dir", help="key dir (default: $PATHFORMER_KEYS, $PATHFORMER_CACHE/keys, ~/.cache/pathformer/keys)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("ensure", "create", "rotate"):
        s = sub.add_parser(name)
        s.add_argument("key_ids", nargs="+")
    sub.add_parser("show")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "show":
            d = key_dir(a.dir)
            for p in sorted(d.glob("*.key")):
                try:
                    load_key(p)
                    state = "ok"
                except KeyFileError as e:
                    state = f"REFUSED: {e}"
                print(f"{p.stem}\t{stat.S_IMODE(p.stat().st_mode):04o}\t{p}\t{state}")
            return 0
        for kid in a.key_ids:
            if a.cmd == "ensure":
                made = ensure_keys([kid], a.dir)
                print(f"{kid}\t{'created' if made else 'ok'}\t{key_path(kid, a.dir)}")
            elif a.cmd == "create":
                print(f"{kid}\tcreated\t{create_key(kid, a.dir)}")
            else:
                print(f"{kid}\trotated\t{rotate_key(kid, a.dir)}")
    except KeyFileError as e:
        print(f"pathformer keys: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
