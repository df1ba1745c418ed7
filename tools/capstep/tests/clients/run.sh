#!/usr/bin/env bash
# The proofs with clients nobody at capstep wrote (README.md beside this
# file), on a fresh log and a live run:
#   1. a short lockstep run of scenarios/sensor-faults.toml (NaN, NaN payloads,
#      ±inf and -0.0 in Sensors), logged, with the logger's reference of what
#      the pipeline published (CAPSTEP_LOG_REFERENCE);
#   2. two independent readers decode every message of that log and compare
#      its floats bit for bit with the reference: Node @mcap/core (files.mjs)
#      and Python mcap (../read_log.py);
#   3. the published Foxglove Studio 1.48 bundle opens it in headless Chromium
#      through its remote-file data source (studio.mjs);
#   4. a realtime run with --foxglove: the @foxglove/ws-protocol client
#      (live.mjs) decodes >= 100 messages of /state, /step_plan and /tf while a
#      bad client (badclient.mjs) connects, sends garbage and drops the
#      connection every second; the run must have 0 missed deadlines.
# Installs its parts first (pinned; Debian's chromium-headless-shell). A part
# that cannot be installed fails the script: nothing is skipped.
#
#   tools/capstep/tests/clients/run.sh [path/to/capstep]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../../../.." && pwd)"
exe="${1:-${CARGO_TARGET_DIR:-$repo/target}/release/capstep}"
[ -x "$exe" ] || { echo "clients: no capstep binary at $exe (build it first)" >&2; exit 1; }
step() { echo "clients: $*" >&2; }

step "installing the clients (pinned)"
if ! command -v chromium-headless-shell >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq chromium-headless-shell >/dev/null
fi
chromium="$(command -v chromium-headless-shell)"
python3 -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
npm ci --prefix "$here" --no-audit --no-fund --loglevel=error
node --version >&2
"$chromium" --version >&2 || true

work="$(mktemp -d "${TMPDIR:-/tmp}/capstep-clients.XXXXXX")"
inst="clients-$$"
step "1/4 a fresh log (lockstep, sensor faults, 3 s) in $work"
CAPSTEP_LOG_REFERENCE="$work/ref.jsonl" "$exe" launch "$repo/launch.toml" --lockstep \
  --scenario "$repo/scenarios/sensor-faults.toml" --duration 3 \
  --log "$work/run.mcap" --instance "$inst-log" --report "$work/run.json" >"$work/run.out" 2>&1 \
  || { tail -30 "$work/run.out" >&2; exit 1; }

step "2/4 readers: @mcap/core (Node) and mcap (Python), floats bit for bit"
node "$here/files.mjs" "$work/run.mcap" "$work/ref.jsonl" | tee "$work/files.json"
python3 "$repo/tools/capstep/tests/read_log.py" "$work/run.mcap" "$work/ref.jsonl" >"$work/python.json"
python3 - "$work/python.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["reference"]
print(json.dumps({"reader": "python mcap 1.6.0 + mcap-ros2-support + mcap-protobuf-support", **r}))
assert r["mismatch_count"] == 0 and r["messages"] > 0, r
PY

step "3/4 Foxglove Studio 1.48 (npm @foxglove/studio-base) opens the log"
node "$here/studio.mjs" "$work/run.mcap" "$chromium"

step "4/4 live view: ws-protocol client + a bad client, realtime 12 s"
port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"$exe" launch "$repo/launch.toml" --realtime --duration 12 --foxglove "127.0.0.1:$port" \
  --instance "$inst-live" --report "$work/live.json" >"$work/live.out" 2>&1 &
launch=$!
node "$here/badclient.mjs" "ws://127.0.0.1:$port" 10 >"$work/bad.json" &
bad=$!
live_ok=0
node "$here/live.mjs" "ws://127.0.0.1:$port" 100 40 | tee "$work/live-client.json" || live_ok=1
wait "$bad" || true
wait "$launch" || { tail -30 "$work/live.out" >&2; exit 1; }
cat "$work/bad.json"
python3 - "$work/live.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(json.dumps({"run": r["outcome"], "missed_deadlines": r["missed_deadlines"], "cycles": r["cycles"]}))
assert r["outcome"] == "completed" and r["missed_deadlines"] == 0, r
PY
[ "$live_ok" = 0 ] || { echo "clients: the live client failed" >&2; exit 1; }
step "all third-party checks passed"
rm -rf "$work"
