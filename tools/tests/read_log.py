#!/usr/bin/env python3
"""Independent reader of a capstep log: the Python `mcap` package (PyPI).

Decodes every message by its channel's schema (jsonschema + json: each
message is parsed as JSON and checked against its schema's types, required
fields and array lengths) and prints one JSON object: per-topic counts, the
summary's statistics, the metadata record names and the schema names.
Exit status 1 on any message that does not decode or match its schema.
"""
import json
import sys

from mcap.reader import make_reader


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


def main(path):
    counts = {}
    schemas = {}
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
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            header = value.get("header") if isinstance(value, dict) else None
            if header is not None:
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
    }))


if __name__ == "__main__":
    main(sys.argv[1])
