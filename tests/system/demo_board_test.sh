#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The bench path without hardware: scripts/demo --board emu (lucid-board-emu: the board's loop
# around the simulated bench behind a pty; lucid-hw-bridge; lcm-logger). The transparency ratio
# must be at most 0.03 and nothing lost, neither by the board nor on the link; the summary adds
# the link's statistics. Args: SOURCE_DIR BUILD_DIR PORT
set -u
src=$1 build=$2 port=$3
export LUCID_BUILD_DIR=$build
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"; pkill -KILL -f "239.255.76.67:$port" 2>/dev/null' EXIT
fail=0
"$src/scripts/demo" --board emu --duration 3 --port "$port" --out "$tmp/run" > "$tmp/out.txt" 2>&1
rc=$?
cat "$tmp/out.txt"
[ $rc -eq 0 ] || { echo "FAIL: scripts/demo --board emu exited with $rc"; exit 1; }
for pattern in "transparency ratio" "lost samples" "board link (emu, controlled run)" "telemetry frames"; do
  grep -qF -- "$pattern" "$tmp/out.txt" || { echo "FAIL: summary lacks '$pattern'"; fail=1; }
done
"$src/.venv/bin/python" - "$tmp/run/summary.json" <<'PY' || fail=1
import json, sys
s = json.load(open(sys.argv[1]))
ratio, lost, link = s["transparency_ratio"], s["lost"], s["link"]
assert 0 < ratio <= 0.03, f"transparency ratio {ratio}"
assert lost["estimates_missing"] == 0 and lost["command_seq_gaps"] == 0, lost
assert lost["telemetry_seq_gaps"] == 0 and link["crc_errors"] == 0 and link["reconnects"] == 0, link
assert s["controlled"]["board"] == "emu" and s["controlled"]["ticks"] == 15000, s["controlled"]
assert s["controlled"]["board_faults"] == 0, s["controlled"]
print(f"demo --board emu: ratio {ratio:.4f}, nothing lost, {link['telemetry']} telemetry frames")
PY
# The log holds the board's path like the simulator's: lucid metrics reads it unchanged.
"$src/.venv/bin/python" - "$tmp/run/summary.json" "$tmp/run/metrics.json" <<'PY' || fail=1
import json, sys
s, m = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert abs(m["transparency_ratio"] - s["transparency_ratio"]) < 0.05 * s["transparency_ratio"], (m["transparency_ratio"], s["transparency_ratio"])
print(f"lucid metrics from the log: ratio {m['transparency_ratio']:.4f}")
PY
exit $fail
