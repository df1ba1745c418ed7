#!/usr/bin/env bash
# The fault table of BENCHMARKS.md ("Faults beyond a crash"): one realtime
# run of scenarios/swap-pushes.toml per fault, with the shipped launch file,
# the fault injected by a [[process_fault]] (or, for the full disk, a 4 MiB
# tmpfs as the log's directory; needs root). Each fault comes 20 ms before
# a 3 N·s push, on the spot (6.28 s, push at 6.30 s) or walking forward
# (14.98 s, push at 15.00 s). Prints one markdown row per run; "log lost" is
# sim time recorded but not readable: up to the kill, or up to the time the
# disk filled, for those faults, else up to the end.
# Usage: [PHASES="spot forward"] [ROWS="stall:balance kill:motion ..."] scripts/fault-table.sh
set -euo pipefail
cd "$(dirname "$0")/.."
B=target/release/capstep
out=$(mktemp -d)
grep -v '^scenario = ' launch.toml > "$out/launch.toml"
rows=${ROWS:-"stall:estimator stall:balance stall:motion kill:estimator kill:balance kill:motion \
delay:estimator delay:balance delay:motion stall:logger kill:logger disk:logger stall:simulator"}
echo "| fault | phase | fell | missed deadlines | detection ms | back after ms | push during the fault | log lost s | restart cause / outcome |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for phase in ${PHASES:-spot forward}; do
  at=6.28; [ "$phase" = forward ] && at=14.98
  for row in $rows; do
    kind=${row%%:*}; proc=${row#*:}
    scn="$out/$kind-$proc-$phase.toml"
    cp scenarios/swap-pushes.toml "$scn"
    log="$out/$kind-$proc-$phase.mcap"
    case $kind in
      stall) d=2.0; [ "$proc" = simulator ] && d=0.05
             printf '[[process_fault]]\nat = %s\nprocess = "%s"\nkind = "stall"\nduration = %s\n' "$at" "$proc" "$d" >> "$scn" ;;
      kill)  printf '[[process_fault]]\nat = %s\nprocess = "%s"\nkind = "kill"\n' "$at" "$proc" >> "$scn" ;;
      # 1.5 periods of 200 Hz.
      delay) printf '[[process_fault]]\nat = %s\nprocess = "%s"\nkind = "delay"\nduration = 2.0\ndelay_ms = 7.5\n' "$at" "$proc" >> "$scn" ;;
      disk)  mnt="$out/disk-$phase"; mkdir -p "$mnt"
             mount -t tmpfs -o size=4m tmpfs "$mnt"; log="$mnt/run.mcap" ;;
    esac
    $B launch "$out/launch.toml" --realtime --instance "ft-$$-$kind-$proc" --scenario "$scn" \
      --log "$log" --report "$out/r.json" > "$out/run.log" 2>&1 || true
    python3 - "$out/r.json" "$log" "$kind:$proc" "$phase" "$at" "$out/run.log" <<'PY'
import json, re, sys
from mcap.stream_reader import StreamReader
from mcap.records import Message
rep, log, fault, phase, at, console = sys.argv[1:7]
at = float(at)
r = json.load(open(rep))
# The log as far as it reads, without its summary (a killed logger has none).
last = 0.0
try:
    with open(log, "rb") as f:
        for rec in StreamReader(f, skip_magic=False).records:
            if isinstance(rec, Message):
                last = max(last, rec.log_time * 1e-9)
except Exception:
    pass
# Lost: what was recorded before the logger stopped (killed at the fault's
# time, or the time its disk filled) but is not readable; else to the end.
end = r.get("sim_time", 0.0)
if fault == "kill:logger":
    end = at
full = re.search(r'"disk_full":\{[^}]*"t":([0-9.]+)', open(console, errors="replace").read())
if full:
    end = float(full.group(1))
lost = max(0.0, end - last)
x = r["restarts"][0] if r["restarts"] else {}
f = r["process_faults"][0] if r["process_faults"] else {}
ms = lambda v: "-" if v is None else f"{v * 1e3:.1f}"
push = next((p for p in r["pushes"] if p["at"] >= at), None)
push_txt = "-" if push is None else ("recovered in %s" % push["steps_to_recover"] if push["recovered"] else "NOT recovered")
why = x.get("cause") or f.get("outcome") or ""
print(f"| {fault} | {phase} | {'FELL' if r['fell'] else 'no'} | {r['missed_deadlines']} | {ms(x.get('detection_s'))} "
      f"| {ms(x.get('back_after_s'))} | {push_txt} | {lost:.2f} | {why} |")
PY
    [ "$kind" = disk ] && umount "$mnt"
  done
done
