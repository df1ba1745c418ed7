#!/usr/bin/env python3
"""Independent reader of a capstep log: the Python `mcap` package (PyPI) with
its decoders, `mcap-ros2-support` (ros2msg + cdr: every capstep topic,
`/robot_description`) and `mcap-protobuf-support` (protobuf: `/tf`,
`/markers`, `/log`, the Foxglove SDK's schemas).

Decodes every message by its channel's schema and prints one JSON object:
per-topic counts, the summary's statistics, the metadata records, the schema
names, the first cycle k of each cycle topic, and every NaN, infinity and
negative zero of the capstep messages with its field path and bits.

`read_log.py LOG REFERENCE.jsonl` also compares, bit for bit, the floats of
every capstep message with the reference the logger wrote from the bus
samples (`CAPSTEP_LOG_REFERENCE`: one JSON line per message, `topic`, `k`,
`floats` as 16 hex digits each, in field order), and reports `reference`.

JSON logs of older capstep versions (jsonschema + json, NaN and ±inf as
`<field>!` strings) are decoded too.

Exit status 1 on any message that does not decode, or on a reference mismatch.
"""
import json
import math
import struct
import sys
from collections import defaultdict

from mcap.decoder import DecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory


def bits_of(value):
    return "%016x" % struct.unpack("<Q", struct.pack("<d", value))[0]


def is_special(bits):
    exponent = (int(bits, 16) >> 52) & 0x7FF
    return exponent == 0x7FF or bits == "8000000000000000"


def ros2_leaves(value, path, out):
    """(path, kind, value) of every scalar of a decoded ROS 2 message, in
    field order. kind: 'f' float (value = bits), 'i' integer, 'b' bool."""
    if isinstance(value, (bytes, bytearray)):
        for i, b in enumerate(value):
            out.append((f"{path}[{i}]", "i", b))
    elif isinstance(value, (list, tuple)):
        for i, sub in enumerate(value):
            ros2_leaves(sub, f"{path}[{i}]", out)
    elif isinstance(value, bool):
        out.append((path, "b", value))
    elif isinstance(value, float):
        out.append((path, "f", bits_of(value)))
    elif isinstance(value, int):
        out.append((path, "i", value))
    elif isinstance(value, str):
        out.append((path, "s", value))
    elif hasattr(value, "__slots__"):
        for name in value.__slots__:
            ros2_leaves(getattr(value, name), f"{path}.{name}" if path else name, out)
    else:
        # numpy arrays and the like
        try:
            for i, sub in enumerate(list(value)):
                ros2_leaves(sub, f"{path}[{i}]", out)
        except TypeError:
            raise ValueError(f"{path}: cannot flatten {type(value)}")


def json_float_bits(text):
    if text.startswith("NaN:0x"):
        return text[6:]
    value = {"NaN": float("nan"), "Infinity": float("inf"), "-Infinity": float("-inf")}.get(text)
    if value is None:
        value = float(text)
    return bits_of(value)


def json_leaves(value, path, out, exact=False):
    """Leaves of a JSON-log message (older capstep): `<field>!` keys hold
    the exact string form of floats."""
    if isinstance(value, dict):
        for key, sub in value.items():
            name = key[:-1] if key.endswith("!") else key
            json_leaves(sub, f"{path}.{name}" if path else name, out, key.endswith("!"))
    elif isinstance(value, list):
        for i, sub in enumerate(value):
            json_leaves(sub, f"{path}[{i}]", out, exact)
    elif exact:
        out.append((path, "f", json_float_bits(value)))
    elif isinstance(value, bool):
        out.append((path, "b", value))
    elif isinstance(value, float):
        out.append((path, "f", bits_of(value)))
    elif isinstance(value, int):
        out.append((path, "i", value))


class JsonDecoderFactory(DecoderFactory):
    """json messages (JSON logs of older capstep versions)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return json.loads
        return None


def main():
    path = sys.argv[1]
    reference = None
    if len(sys.argv) > 2:
        reference = defaultdict(list)
        with open(sys.argv[2]) as f:
            for line in f:
                r = json.loads(line)
                reference[r["topic"]].append(r)
    counts = defaultdict(int)
    schemas = {}
    first_k = {}
    specials = defaultdict(list)
    position = defaultdict(int)
    mismatches = []
    compared_messages = 0
    compared_floats = 0
    with open(path, "rb") as f:
        reader = make_reader(
            f,
            decoder_factories=[
                Ros2DecoderFactory(),
                ProtobufDecoderFactory(),
                JsonDecoderFactory(),
            ],
        )
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            topic = channel.topic
            counts[topic] += 1
            schemas[topic] = schema.name if schema else None
            capstep = schema is not None and (
                schema.name.startswith("capstep/msg/") or schema.name.startswith("capstep.")
            )
            if not capstep:
                continue
            leaves = []
            if channel.message_encoding == "cdr":
                ros2_leaves(decoded, "", leaves)
            else:
                json_leaves(decoded, "", leaves)
            k = next((v for p, _, v in leaves if p == "header.k"), None)
            for p, kind, v in leaves:
                if kind == "f" and is_special(v):
                    specials[topic].append([k, p, v])
            if k is not None and topic not in first_k:
                first_k[topic] = k
            if reference is not None:
                i = position[topic]
                position[topic] += 1
                refs = reference.get(topic, [])
                if i >= len(refs):
                    mismatches.append(f"{topic} message {i}: not in the reference")
                    continue
                want = refs[i]
                got = [v for _, kind, v in leaves if kind == "f"]
                names = [p for p, kind, _ in leaves if kind == "f"]
                compared_messages += 1
                compared_floats += len(got)
                if want["k"] != k:
                    mismatches.append(f"{topic} message {i}: k {k}, reference {want['k']}")
                elif got != want["floats"]:
                    bad = next(
                        (j for j, (a, b) in enumerate(zip(got, want["floats"])) if a != b),
                        min(len(got), len(want["floats"])),
                    )
                    mismatches.append(
                        f"{topic} k {k}: {names[bad] if bad < len(names) else '?'} "
                        f"bits {got[bad] if bad < len(got) else None}, "
                        f"reference {want['floats'][bad] if bad < len(want['floats']) else None}"
                    )
    metadata = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for m in reader.iter_metadata():
            metadata[m.name] = dict(m.metadata)
        attachments = [a.name for a in reader.iter_attachments()]
    stats = summary.statistics
    out = {
        "counts": dict(counts),
        "schemas": schemas,
        "first_k": first_k,
        "specials": dict(specials),
        "metadata": metadata,
        "attachments": attachments,
        "chunks": len(summary.chunk_indexes),
        "compression": sorted({c.compression for c in summary.chunk_indexes}),
        "encodings": {
            ch.topic: [summary.schemas[ch.schema_id].encoding, ch.message_encoding]
            for ch in summary.channels.values()
        },
        "statistics": {
            "messages": stats.message_count,
            "channels": {
                summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()
            },
        },
    }
    if reference is not None:
        missing = [
            f"{topic}: {len(refs) - position[topic]} reference messages not in the log"
            for topic, refs in reference.items()
            if position[topic] < len(refs)
        ]
        mismatches.extend(missing)
        out["reference"] = {
            "messages": compared_messages,
            "floats": compared_floats,
            "mismatches": mismatches[:20],
            "mismatch_count": len(mismatches),
        }
    print(json.dumps(out))
    if reference is not None and mismatches:
        sys.exit(1)


if __name__ == "__main__":
    main()
