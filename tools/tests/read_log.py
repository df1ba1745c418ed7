#!/usr/bin/env python3
"""Independent reader of a capstep log: the Python `mcap` package (PyPI).

Decodes every message by its channel's schema (jsonschema + json: each
message is parsed as JSON and validated against its schema, by the
`jsonschema` package when it is installed, else by the subset checker below)
and prints one JSON object: per-topic counts, the summary's statistics, the
metadata record names, the schema names, and every NaN, infinity and
negative zero of the capstep messages, with its bits (NaN and ±∞ decoded
from capstep's exact string form, `<field>!`).
Exit status 1 on any message that does not decode or match its schema.
"""
import json
import math
import re
import struct
import sys

from mcap.reader import make_reader

try:
    import jsonschema
except ImportError:
    jsonschema = None


def float_bits(text):
    """Bits (hex) of one element of the exact string form."""
    if text.startswith("NaN:0x"):
        return text[6:]
    value = {"NaN": float("nan"), "Infinity": float("inf"), "-Infinity": float("-inf")}.get(text)
    if value is None:
        value = float(text)
    return "%016x" % struct.unpack("<Q", struct.pack("<d", value))[0]


def specials(value, path, out):
    """Collects (path, bits) of every NaN, ±inf (in `<field>!` keys) and -0.0."""
    if isinstance(value, dict):
        for key, sub in value.items():
            if key.endswith("!"):
                flat(sub, f"{path}.{key[:-1]}", out)
            else:
                specials(sub, f"{path}.{key}", out)
    elif isinstance(value, list):
        for i, sub in enumerate(value):
            specials(sub, f"{path}[{i}]", out)
    elif isinstance(value, float) and value == 0.0 and math.copysign(1.0, value) < 0:
        out.append([path.lstrip("."), "8000000000000000"])


def flat(value, path, out):
    if isinstance(value, list):
        for i, sub in enumerate(value):
            flat(sub, f"{path}[{i}]", out)
    else:
        bits = float_bits(value)
        exponent = (int(bits, 16) >> 52) & 0x7FF
        if exponent == 0x7FF or bits == "8000000000000000":
            out.append([path.lstrip("."), bits])


def check(value, schema, path):
    """Checks `value` against the subset of JSON Schema the log uses."""
    t = schema.get("type")
    if t == "object":
        if not isinstance(value, dict):
            raise ValueError(f"{path}: expected an object, got {value!r}")
        for key in schema.get("required", []):
            if key not in value:
                raise ValueError(f"{path}: missing field {key!r}")
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                check(value[key], sub, f"{path}.{key}")
        for pattern, sub in schema.get("patternProperties", {}).items():
            for key in value:
                if re.search(pattern, key):
                    check(value[key], sub, f"{path}.{key}")
        for part in schema.get("allOf", []):
            alternatives = part.get("oneOf", [])
            met = [all(k in value for k in a.get("required", [])) for a in alternatives]
            if alternatives and sum(met) != 1:
                raise ValueError(f"{path}: not exactly one of {alternatives}")
    elif t == "array":
        if not isinstance(value, list):
            raise ValueError(f"{path}: expected an array, got {value!r}")
        if "minItems" in schema and len(value) < schema["minItems"]:
            raise ValueError(f"{path}: {len(value)} items < {schema['minItems']}")
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            raise ValueError(f"{path}: {len(value)} items > {schema['maxItems']}")
        for i, item in enumerate(value):
            check(item, schema.get("items", {}), f"{path}[{i}]")
    elif t == "number":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{path}: expected a number, got {value!r}")
    elif t == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{path}: expected an integer, got {value!r}")
    elif t == "boolean":
        if not isinstance(value, bool):
            raise ValueError(f"{path}: expected a boolean, got {value!r}")
    elif t == "string":
        if not isinstance(value, str):
            raise ValueError(f"{path}: expected a string, got {value!r}")
        if "pattern" in schema and not re.search(schema["pattern"], value):
            raise ValueError(f"{path}: {value!r} does not match {schema['pattern']}")


def main(path):
    counts = {}
    schemas = {}
    found_specials = {}
    validators = {}
    first_k = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        parsed = {}
        for schema, channel, message in reader.iter_messages():
            if schema.encoding != "jsonschema" or channel.message_encoding != "json":
                raise ValueError(f"{channel.topic}: unexpected encoding {schema.encoding}/{channel.message_encoding}")
            if schema.id not in parsed:
                parsed[schema.id] = json.loads(schema.data)
            value = json.loads(message.data)
            check(value, parsed[schema.id], channel.topic)
            if jsonschema is not None:
                if schema.id not in validators:
                    cls = jsonschema.validators.validator_for(parsed[schema.id])
                    cls.check_schema(parsed[schema.id])
                    validators[schema.id] = cls(parsed[schema.id])
                validators[schema.id].validate(value)
            found = []
            if schema.name.startswith("capstep."):
                specials(value, "", found)
            if found:
                k = value["header"]["k"] if "header" in value else None
                found_specials.setdefault(channel.topic, []).extend([k] + f for f in found)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            header = value.get("header") if isinstance(value, dict) else None
            if header is not None and "t" in header:
                if message.log_time != round(header["t"] * 1e9):
                    raise ValueError(f"{channel.topic}: log time {message.log_time} != sim time {header['t']}")
                first_k.setdefault(channel.topic, header["k"])
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
    stats = summary.statistics
    by_channel = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
    print(json.dumps({
        "counts": counts,
        "schemas": schemas,
        "first_k": first_k,
        "statistics": {"messages": stats.message_count, "channels": by_channel},
        "chunks": stats.chunk_count,
        "compression": sorted({c.compression for c in summary.chunk_indexes}),
        "metadata": metadata,
        "attachments": attachments,
        "validator": "jsonschema" if jsonschema is not None else "subset",
        "specials": found_specials,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
