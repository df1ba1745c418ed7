#!/usr/bin/env python3
"""Continuity of the joint targets across hot-swaps, from a capstep log
(read with the Python `mcap` package and its ROS 2 decoder,
`mcap-ros2-support`, independent of capstep's reader).

Prints one JSON object:
- cycles: cycles with JointTargets; duplicates: cycles published more than
  once (two motion processes at once); gaps: cycles in the range with none;
- swaps: [{k, from, to, dq}] for every cycle whose generation differs from
  the previous cycle's, dq the largest |q[k] - q[k-1]| over the joints, rad;
- dq_max_normal: the largest |q[k] - q[k-1]| over every other cycle, rad;
- events: the launcher's process events (/events) as logged;
- topic_duplicates: for /state and /step_plan, the cycles published more
  than once (a stalled layer and its replacement both publishing).
"""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def plain(m):
    """A decoded ROS 2 message as a dict (nested messages too)."""
    if hasattr(m, "__slots__"):
        return {k: plain(getattr(m, k)) for k in m.__slots__}
    if isinstance(m, (bytes, bytearray)):
        return list(m)
    if isinstance(m, (list, tuple)):
        return [plain(x) for x in m]
    return m


def main(path):
    q = {}
    gen = {}
    dupes = []
    events = []
    seen = {"/state": set(), "/step_plan": set()}
    topic_dupes = {t: [] for t in seen}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages(
            topics=["/joint_targets", "/events", *seen]
        ):
            if channel.topic in seen:
                k = decoded.header.k
                if k in seen[channel.topic]:
                    topic_dupes[channel.topic].append(k)
                seen[channel.topic].add(k)
                continue
            if channel.topic == "/joint_targets":
                m = plain(decoded)
                k = m["header"]["k"]
                legs = m["q"]
                vals = [legs[s][j] for s in ("left", "right") for j in sorted(legs[s])]
                if k in q:
                    dupes.append(k)
                q[k] = vals
                gen[k] = m["generation"]
            elif channel.topic == "/events":
                events.append(plain(decoded))
    ks = sorted(q)
    gaps = [k for k in range(ks[0], ks[-1] + 1) if k not in q] if ks else []
    swaps = []
    normal = 0.0
    for a, b in zip(ks, ks[1:]):
        if b != a + 1:
            continue
        dq = max(abs(x - y) for x, y in zip(q[a], q[b]))
        if gen[b] != gen[a]:
            swaps.append({"k": b, "from": gen[a], "to": gen[b], "dq": dq})
        else:
            normal = max(normal, dq)
    print(json.dumps({
        "cycles": len(ks),
        "duplicates": dupes,
        "gaps": gaps,
        "swaps": swaps,
        "dq_max_normal": normal,
        "events": events,
        "topic_duplicates": topic_dupes,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
