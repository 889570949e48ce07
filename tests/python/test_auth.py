"""Authenticated commands, Python side: key files, signing, every rejection reason."""
import hashlib
import hmac
import os

import pytest

from pathformer import auth
from pathformer.sim import lcm_types, messages

CH = "PATHFORMER_TASK_REQUEST"


def _task(rid=1):
    t = lcm_types.load()
    m = t.task_request_t()
    m.utime, m.request_id, m.instruction, m.primitive = 1, rid, "reach 200 -230 5", 0
    m.target_mm, m.decoder, m.beam_width, m.preempt = [0.0, 0.0, 0.0], "greedy", 1, False
    return m


@pytest.fixture()
def keys(tmp_path):
    d = tmp_path / "keys"
    auth.ensure_keys(["cmd", "test", "daemon"], d)
    return d


def test_key_files_are_private_and_strict(keys):
    assert oct(keys.stat().st_mode & 0o777) == "0o700"
    p = keys / "cmd.key"
    assert oct(p.stat().st_mode & 0o777) == "0o600"
    k = auth.load_key(p)
    assert k.key_id == "cmd" and len(k.secret) == 32 and "secret" not in repr(k)
    for mode in (0o644, 0o640, 0o604, 0o620):
        os.chmod(p, mode)
        with pytest.raises(auth.KeyFileError, match="readable by group or others"):
            auth.load_key(p)
    os.chmod(p, 0o600)
    assert auth.ensure_keys(["cmd"], keys) == []           # exists: checked, not replaced
    with pytest.raises(auth.KeyFileError, match="missing"):
        auth.load_key_id("nobody", keys)
    old = auth.load_key(p).secret
    auth.rotate_key("cmd", keys)
    assert auth.load_key(p).secret != old
    good = p.read_text()
    for bad in ("", good.replace("v1", "v2"), good.replace("secret ", "secret X"), good + "more\n",
                good.replace("key_id cmd", "key_id other"), good.upper()):
        p.write_text(bad)
        os.chmod(p, 0o600)
        with pytest.raises(auth.KeyFileError):
            auth.load_key(p)
    with pytest.raises(auth.KeyFileError):
        auth.key_path("../etc", keys)
    (keys / "link.key").symlink_to(keys / "test.key")
    with pytest.raises(auth.KeyFileError):
        auth.load_key(keys / "link.key")


def test_sign_verify_and_every_rejection(keys):
    signer = auth.Signer.from_key_id("cmd", keys)
    v = auth.Verifier.from_key_ids(["cmd", "test"], keys, window_us=1_000_000)
    t = lcm_types.load()
    data = signer.sign(_task(), CH)
    # The tag is the encoding's last 32 bytes (the C++ verifier relies on it) and is the HMAC of
    # the documented bytes.
    m = t.task_request_t.decode(data)
    assert data[-32:] == m.auth.tag
    secret = auth.load_key_id("cmd", keys).secret
    assert hmac.new(secret, b"pathformer-auth-v1\0" + CH.encode() + b"\0" + data[:-32] + bytes(32),
                    hashlib.sha256).digest() == m.auth.tag
    assert v.verify(m, CH) == "cmd"

    def reason(raw, channel=CH, now=None):
        with pytest.raises(auth.AuthRejected) as e:
            v.verify(t.task_request_t.decode(raw), channel, now)
        return e.value.reason

    assert reason(data) == "replayed"
    fresh = signer.sign(_task(2), CH)
    assert reason(fresh, channel="PATHFORMER_ESTOP") == "bad_tag"      # another channel
    for i in range(len(fresh)):                                         # every byte of body and tag
        flipped = bytearray(fresh)
        flipped[i] ^= 0x01 << (i % 8)
        try:
            msg = messages._decode(t.task_request_t, bytes(flipped))
        except messages.MessageRejected:
            continue                                                    # no longer decodes: rejected before auth
        with pytest.raises(auth.AuthRejected):
            v.verify(msg, CH)
    assert reason(auth.unsigned(_task()).encode()) == "unauthenticated"
    assert reason(auth.Signer(auth.Key("mallory", bytes(32))).sign(_task(), CH)) == "unknown_key"
    assert reason(auth.Signer(auth.Key("test", bytes(32))).sign(_task(), CH)) == "bad_tag"  # wrong secret
    m = t.task_request_t.decode(fresh)
    assert reason(fresh, now=m.auth.utime + 1_000_001) == "stale"
    assert reason(fresh, now=m.auth.utime - 1_000_001) == "stale"
    assert v.verify(t.task_request_t.decode(fresh), CH) == "cmd"       # the forgeries did not block it
    s = v.summary()
    assert s["accepted"] == 2 and s["rejected"]["replayed"] == 1 and s["rejected"]["stale"] == 2
    assert s["rejected"]["unauthenticated"] == 1 and s["rejected"]["unknown_key"] >= 1   # bit flips of key_id too


def test_counter_grows_across_signers_sharing_a_key(keys):
    a = auth.Signer.from_key_id("cmd", keys, )
    b = auth.Signer.from_key_id("cmd", keys)
    v = auth.Verifier.from_key_ids(["cmd"], keys)
    t = lcm_types.load()
    for s in (a, b, a, b):                     # short-lived processes one after the other
        assert v.verify(t.task_request_t.decode(s.sign(_task(), CH)), CH) == "cmd"


def test_key_tool(keys, capsys):
    assert auth.main(["--dir", str(keys), "ensure", "cmd", "extra"]) == 0
    assert "extra\tcreated" in capsys.readouterr().out
    os.chmod(keys / "extra.key", 0o644)
    assert auth.main(["--dir", str(keys), "show"]) == 0
    assert "REFUSED" in capsys.readouterr().out
    assert auth.main(["--dir", str(keys), "ensure", "extra"]) == 1
