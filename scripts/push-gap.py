#!/usr/bin/env python3
"""The motion pendulum against the pushed trunk, from a run's MCAP log.

Per control cycle in [T0, T1]: the support sign, the lateral c_y and ċ_y
of the estimator (/state) and of the motion pendulum (/motion_state),
the ground truth's trunk-point velocity relative to the stance sole
(central difference over two cycles), the stance sole's and the trunk's
roll, and the ground's CoP relative to the stance sole (/ground_truth).
With no window given, the largest |ċ_y| gap between the estimator and the
pendulum over the whole log, and its 99th percentile, after 1 s.
BENCHMARKS.md, "The servo fight after a push", was read this way.

The log comes from `capstep launch ... --lockstep --log FILE.mcap`; the
readers are the pinned ones of tools/capstep/tests/clients/requirements.txt.

Usage: scripts/push-gap.py LOG.mcap [T0 T1]
"""
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TOPICS = ["/state", "/motion_state", "/ground_truth"]


def read(path):
    out = {t: {} for t in TOPICS}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=TOPICS):
            out[channel.topic][round(msg.header.t, 4)] = msg
    return out


def roll(q):
    w, x, y, z = q
    return math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))


def trunk_y(g, k):
    """The trunk point's y relative to sole k (0 left, 1 right), W, m."""
    return g.trunk_pos[1] - g.foot_pos[3 * k + 1]


def main():
    if len(sys.argv) not in (2, 4):
        sys.exit(__doc__)
    d = read(sys.argv[1])
    state, motion, truth = (d[t] for t in TOPICS)
    if len(sys.argv) == 2:
        gaps = sorted(
            abs(s.c[3] - motion[t].c[3])
            for t, s in state.items()
            if t > 1.0 and s.valid and t in motion
            and getattr(s, "lambda") == getattr(motion[t], "lambda")
        )
        if not gaps:
            sys.exit("no cycle with both /state and /motion_state after 1 s")
        p99 = gaps[min(len(gaps) - 1, int(0.99 * len(gaps)))]
        print(f"{len(gaps)} cycles: |estimated ċ_y - pendulum ċ_y| max {gaps[-1]:.4f}, p99 {p99:.4f} m/s")
        return
    t0, t1 = float(sys.argv[2]), float(sys.argv[3])
    times = sorted(truth)
    print("t lambda | est c_y v_y | pendulum c_y v_y | truth trunk v_y | sole roll trunk roll (deg) | CoP_y - sole (m)")
    for i in range(1, len(times) - 1):
        t = times[i]
        if not (t0 <= t <= t1) or t not in state or t not in motion:
            continue
        s, m, g = state[t], motion[t], truth[t]
        k = 1 if getattr(s, "lambda") == 1 else 0  # +1: right-foot support
        a, b = truth[times[i - 1]], truth[times[i + 1]]
        v = (trunk_y(b, k) - trunk_y(a, k)) / (times[i + 1] - times[i - 1])
        cop = g.cop[1] - g.foot_pos[3 * k + 1]
        print(
            f"{t:.3f} {getattr(s, 'lambda'):+d} | {s.c[2]:+.4f} {s.c[3]:+.3f} | "
            f"{m.c[2]:+.4f} {m.c[3]:+.3f} | {v:+.3f} | "
            f"{roll(g.foot_quat[4 * k:4 * k + 4]):+.2f} {roll(g.trunk_quat):+.2f} | {cop:+.4f}"
        )


if __name__ == "__main__":
    main()
