"""The LCM types as JSON: a JSON schema per type, derived from proto_lcm/*.lcm, and lossless
conversion of a message to JSON and back (recordings and the Foxglove bridge).

Why JSON: Foxglove and the `mcap` library read JSON messages with a JSON schema (schema encoding
`jsonschema`, message encoding `json`) and have no LCM decoder. Each schema also carries the LCM
type's fingerprint and its .lcm definition, so a reader can tell exactly which wire type it was.

Mapping (invariant: from_json(to_json(m)).encode() == m.encode() for every message with finite
numbers): integers and booleans as JSON integers / booleans; float and double as numbers, a
non-finite value as null (JSON has no NaN; every reader of the bus rejects non-finite numbers
alike, so the replayed message is refused as the live one was); strings as strings; byte arrays as
base64 strings (`contentEncoding: base64`, as Foxglove expects for bytes); fixed and variable
arrays as JSON arrays; nested LCM structs as nested objects.
"""
from __future__ import annotations

import base64
import dataclasses
import json
import math
import re
from functools import lru_cache
from pathlib import Path

from ..sim import lcm_types

PRIMITIVES_INT = {"int8_t", "int16_t", "int32_t", "int64_t"}
PRIMITIVES_FLOAT = {"float", "double"}


@dataclasses.dataclass(frozen=True)
class Field:
    type: str              # an LCM primitive or a struct name of the package
    name: str
    dims: tuple            # each an int (fixed) or a field name (variable length); () for a scalar


@dataclasses.dataclass(frozen=True)
class StructDef:
    name: str
    fields: tuple
    definition: str        # the .lcm file's text


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def parse_lcm(text: str) -> list[StructDef]:
    """The structs of one .lcm file (constants are skipped: they are not on the wire)."""
    body = _strip_comments(text)
    out = []
    for m in re.finditer(r"struct\s+(\w+)\s*\{(.*?)\}", body, flags=re.S):
        fields = []
        for stmt in m.group(2).split(";"):
            stmt = stmt.strip()
            if not stmt or stmt.startswith("const "):
                continue
            fm = re.fullmatch(r"([\w.]+)\s+(\w+)\s*((?:\[\s*\w+\s*\]\s*)*)", stmt, flags=re.S)
            if fm is None:
                raise ValueError(f"cannot parse field {stmt!r} of struct {m.group(1)}")
            dims = tuple(int(d) if d.isdigit() else d for d in re.findall(r"\[\s*(\w+)\s*\]", fm.group(3)))
            fields.append(Field(fm.group(1).split(".")[-1], fm.group(2), dims))
        out.append(StructDef(m.group(1), tuple(fields), text))
    return out


@lru_cache(maxsize=4)
def structs(proto_dir: Path = lcm_types.PROTO_DIR) -> dict[str, StructDef]:
    out = {}
    for f in lcm_types.lcm_files(proto_dir):
        for s in parse_lcm(f.read_text()):
            out[s.name] = s
    return out


def _type_schema(t: str, defs: dict) -> dict:
    if t in PRIMITIVES_INT:
        return {"type": "integer"}
    if t in PRIMITIVES_FLOAT:
        return {"type": ["number", "null"]}
    if t == "boolean":
        return {"type": "boolean"}
    if t == "string":
        return {"type": "string"}
    return _struct_schema(defs[t], defs)


def _struct_schema(s: StructDef, defs: dict) -> dict:
    props = {}
    for f in s.fields:
        if f.type == "byte" and len(f.dims) == 1:
            node = {"type": "string", "contentEncoding": "base64"}
        else:
            node = {"type": "integer"} if f.type == "byte" else _type_schema(f.type, defs)
            for d in reversed(f.dims):
                node = {"type": "array", "items": node} | ({"minItems": d, "maxItems": d} if isinstance(d, int) else {})
        props[f.name] = node
    return {"type": "object", "title": f"{lcm_types.PACKAGE}.{s.name}", "properties": props,
            "required": [f.name for f in s.fields]}


def schema_name(type_name: str) -> str:
    return f"{lcm_types.PACKAGE}.{type_name}"


@lru_cache(maxsize=None)
def json_schema(type_name: str) -> bytes:
    """The JSON schema (UTF-8 bytes) of an LCM type, with its fingerprint and .lcm definition."""
    defs = structs()
    s = _struct_schema(defs[type_name], defs)
    cls = getattr(lcm_types.load(), type_name)
    s = {"$schema": "https://json-schema.org/draft/2020-12/schema", **s,
         "description": f"LCM type {schema_name(type_name)}, fingerprint 0x{cls._get_packed_fingerprint().hex()}",
         "x-lcm-fingerprint": cls._get_packed_fingerprint().hex(),
         "x-lcm-definition": defs[type_name].definition}
    return json.dumps(s, sort_keys=False).encode()


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _to(t: str, v, defs):
    if t in PRIMITIVES_INT or t == "byte":
        return int(v)
    if t in PRIMITIVES_FLOAT:
        return _num(v)
    if t == "boolean":
        return bool(v)
    if t == "string":
        return v
    return _struct_to(defs[t], v, defs)


def _struct_to(s: StructDef, m, defs) -> dict:
    out = {}
    for f in s.fields:
        v = getattr(m, f.name)
        if f.type == "byte" and len(f.dims) == 1:
            out[f.name] = base64.b64encode(bytes(v)).decode("ascii")
        else:
            def rec(x, depth):
                return _to(f.type, x, defs) if depth == len(f.dims) else [rec(e, depth + 1) for e in x]
            out[f.name] = rec(v, 0)
    return out


def to_json(type_name: str, m) -> dict:
    defs = structs()
    return _struct_to(defs[type_name], m, defs)


def _from(t: str, v, defs, types):
    if t in PRIMITIVES_INT or t == "byte":
        return int(v)
    if t in PRIMITIVES_FLOAT:
        return float("nan") if v is None else float(v)
    if t == "boolean":
        return bool(v)
    if t == "string":
        return str(v)
    return _struct_from(defs[t], v, defs, types)


def _struct_from(s: StructDef, d: dict, defs, types):
    m = getattr(types, s.name)()
    for f in s.fields:
        v = d[f.name]
        if f.type == "byte" and len(f.dims) == 1:
            setattr(m, f.name, base64.b64decode(v, validate=True))
        else:
            def rec(x, depth):
                return _from(f.type, x, defs, types) if depth == len(f.dims) else [rec(e, depth + 1) for e in x]
            setattr(m, f.name, rec(v, 0))
    return m


def from_json(type_name: str, d: dict):
    """The LCM message of a JSON object (raises KeyError / ValueError / TypeError on a bad one)."""
    defs = structs()
    return _struct_from(defs[type_name], d, defs, lcm_types.load())


def type_of_bytes(data: bytes) -> str | None:
    """The LCM type whose fingerprint starts data, or None."""
    return _by_fingerprint().get(bytes(data[:8]))


@lru_cache(maxsize=1)
def _by_fingerprint() -> dict:
    t = lcm_types.load()
    return {getattr(t, n)._get_packed_fingerprint(): n for n in structs() if hasattr(t, n)}
